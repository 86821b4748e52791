// Bundle adjustment's reprojection cost: BundleReprojectionAnalyticCost (closed-form
// rigid part, Jets over the projection only) beside autodiff of
// ReprojectionErrorCost<Model, true>, residuals and all four Jacobian blocks, on
// the observations of a generated problem; and whole solves of it.
#include <benchmark/benchmark.h>

#include <memory>

#include "bench/bundle_problem.h"
#include "lib/optim/bundle_adjustment.h"
#include "lib/optim/cost_functions.h"

namespace mvg {
namespace {

template <typename Model>
void BM_Cost(benchmark::State& state) {
  const bool analytic = state.range(0) != 0;
  bench::BundleProblemOptions options;
  options.num_images = 16;
  options.camera_model = Model::kModelId;
  const bench::BundleProblem problem = bench::MakeBundleProblem(options);
  const Reconstruction& r = problem.truth;
  struct Obs {
    std::unique_ptr<ceres::CostFunction> cost;
    const double* parameters[4];
  };
  std::vector<Obs> observations;
  std::vector<Eigen::Vector4d> rotations;
  rotations.reserve(r.images.size() + 1);
  std::map<image_t, const double*> rotation_of;
  for (const auto& [image_id, image] : r.images) {
    rotations.push_back(image.cam_from_world.rotation.coeffs());
    rotation_of[image_id] = rotations.back().data();
  }
  for (const auto& [point3D_id, point3D] : r.points3D) {
    for (const TrackElement& element : point3D.track) {
      const Image& image = r.images.at(element.image_id);
      const Eigen::Vector2d& xy = image.points2D[element.point2D_idx].xy;
      Obs obs;
      if (analytic) {
        obs.cost = std::make_unique<BundleReprojectionAnalyticCost<Model>>(xy);
      } else {
        obs.cost.reset(ReprojectionErrorCost<Model, true>::Create(xy));
      }
      obs.parameters[0] = rotation_of.at(element.image_id);
      obs.parameters[1] = image.cam_from_world.translation.data();
      obs.parameters[2] = point3D.xyz.data();
      obs.parameters[3] = r.cameras.at(image.camera_id).params.data();
      observations.push_back(std::move(obs));
    }
  }
  double residuals[2], j0[8], j1[6], j2[6], j3[2 * Model::kNumParams];
  double* jacobians[4] = {j0, j1, j2, j3};
  for (auto _ : state) {
    for (const Obs& obs : observations) {
      obs.cost->Evaluate(obs.parameters, residuals, jacobians);
      benchmark::DoNotOptimize(j3[0]);
    }
  }
  state.SetItemsProcessed(state.iterations() * observations.size());
  state.SetLabel(analytic ? "analytic" : "autodiff");
}
BENCHMARK_TEMPLATE(BM_Cost, PinholeModel)->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_Cost, RadialModel)->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_Cost, OpenCVModel)->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_Cost, OpenCVFisheyeModel)->Arg(0)->Arg(1);

// A whole solve of a perturbed 100-image problem (about 30000 observations).
void BM_BundleAdjust(benchmark::State& state) {
  bench::BundleProblemOptions options;
  options.num_images = 100;
  bench::BundleProblem problem = bench::MakeBundleProblem(options);
  bench::PerturbBundleProblem(2, problem.extent, 1, 0.02, 0.01, 0.01, &problem.truth);
  BundleAdjustmentOptions ba;
  ba.analytic_jacobians = state.range(0) != 0;
  for (auto _ : state) {
    Reconstruction reconstruction = problem.truth;
    const BundleAdjustmentReport report = BundleAdjust(ba, &reconstruction);
    benchmark::DoNotOptimize(report.final_cost);
  }
  state.SetLabel(ba.analytic_jacobians ? "analytic" : "autodiff");
}
BENCHMARK(BM_BundleAdjust)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvg

BENCHMARK_MAIN();
