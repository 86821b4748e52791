// BundleMinimizer::kSchurLm (lib/optim/schur_lm.h) against Ceres on the
// same problems: both minimize the same cost, so run to tight tolerances
// they must reach the same optimum, whatever the camera model, loss, fixed
// blocks or local mode; and our minimizer must give the same bytes for any
// thread count.
#include "lib/optim/schur_lm.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "bench/bundle_problem.h"
#include "lib/optim/bundle_adjustment.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

// Perturbed as the acceptance perturbation of bundle_adjustment_test.cc:
// poses by 1 degree and 2% of the extent, points by 1%, focal lengths by 1%,
// distortion zeroed; 0.5 px of noise.
Reconstruction PerturbedStart(const bench::BundleProblemOptions& options) {
  const bench::BundleProblem problem = bench::MakeBundleProblem(options);
  Reconstruction start = problem.truth;
  bench::PerturbBundleProblem(options.seed + 1, problem.extent, 1.0, 0.02, 0.01, 0.01, &start);
  return start;
}

bench::BundleProblemOptions SmallProblem(CameraModelId model_id) {
  bench::BundleProblemOptions options;
  options.num_images = 10;
  options.points_per_image = 200;
  options.camera_model = model_id;
  options.seed = 3;
  return options;
}

BundleAdjustmentOptions Tight(BundleAdjustmentOptions options) {
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.max_num_iterations = 200;
  return options;
}

struct Solved {
  BundleAdjustmentReport report;
  Reconstruction model;
};

Solved Solve(BundleAdjustmentOptions options, BundleMinimizer minimizer, const Reconstruction& start) {
  options.minimizer = minimizer;
  Solved solved{{}, start};
  solved.report = BundleAdjust(options, &solved.model);
  return solved;
}

// Same optimum: costs within `cost_tolerance` relative, every camera centre,
// point and camera parameter within `tolerance` (relative to its scale).
void ExpectSameOptimum(const Solved& ceres, const Solved& ours, double cost_tolerance, double tolerance) {
  ASSERT_TRUE(ceres.report.success) << ceres.report.message;
  ASSERT_TRUE(ours.report.success) << ours.report.message;
  EXPECT_EQ(ceres.report.minimizer, "ceres");
  EXPECT_EQ(ours.report.minimizer, "schur_lm");
  // Both stop by the same rule (converged, or both at the iteration limit).
  EXPECT_EQ(ours.report.converged, ceres.report.converged) << ours.report.message << " / " << ceres.report.message;
  EXPECT_LT(ours.report.final_cost, ours.report.initial_cost);
  EXPECT_NEAR(ours.report.final_cost, ceres.report.final_cost, cost_tolerance * ceres.report.final_cost);
  EXPECT_EQ(ours.report.num_parameters, ceres.report.num_parameters);
  EXPECT_EQ(ours.report.num_observations, ceres.report.num_observations);
  double max_centre = 0, max_point = 0;
  for (const auto& [image_id, image] : ceres.model.images) {
    max_centre = std::max(max_centre, (ours.model.images.at(image_id).CenterInWorld() - image.CenterInWorld()).norm());
  }
  for (const auto& [point3D_id, point3D] : ceres.model.points3D) {
    max_point = std::max(max_point, (ours.model.points3D.at(point3D_id).xyz - point3D.xyz).norm());
  }
  EXPECT_LT(max_centre, tolerance);
  EXPECT_LT(max_point, tolerance);
  for (const auto& [camera_id, camera] : ceres.model.cameras) {
    for (size_t k = 0; k < camera.params.size(); ++k) {
      EXPECT_NEAR(ours.model.cameras.at(camera_id).params[k], camera.params[k],
                  tolerance * std::max(1.0, std::abs(camera.params[k])))
          << "camera " << camera_id << " param " << k;
    }
  }
}

// Every camera model, focal length and distortion refined, a shared camera.
TEST(SchurLm, ReachesCeresOptimumForEveryModel) {
  ForEachCameraModel([&](auto model) {
    using Model = decltype(model);
    SCOPED_TRACE(Model::kName);
    const Reconstruction start = PerturbedStart(SmallProblem(Model::kModelId));
    BundleAdjustmentOptions options = Tight({});
    options.refine_cameras = {true, false, true};
    ExpectSameOptimum(Solve(options, BundleMinimizer::kCeres, start), Solve(options, BundleMinimizer::kSchurLm, start),
                      1e-10, 1e-6);
  });
}

// fy tied to fx (CameraRefinement::aspect_ratio false) on every model with
// two focal lengths: both minimizers reach the same optimum, with one
// parameter fewer than fx and fy apart, and fy / fx ends where it started
// (1.003, off the truth's 1) to rounding.
TEST(SchurLm, TiedAspectRatioOnBothMinimizers) {
  for (const CameraModelId model_id :
       {CameraModelId::kPinhole, CameraModelId::kOpenCV, CameraModelId::kOpenCVFisheye, CameraModelId::kFullOpenCV}) {
    SCOPED_TRACE(static_cast<int>(model_id));
    Reconstruction start = PerturbedStart(SmallProblem(model_id));
    for (auto& [camera_id, camera] : start.cameras) camera.params[1] = 1.003 * camera.params[0];
    BundleAdjustmentOptions options = Tight({});
    options.refine_cameras = {true, false, true, false};
    const Solved ceres = Solve(options, BundleMinimizer::kCeres, start);
    const Solved ours = Solve(options, BundleMinimizer::kSchurLm, start);
    ExpectSameOptimum(ceres, ours, 1e-10, 1e-6);
    for (const Solved* solved : {&ceres, &ours}) {
      for (const auto& [camera_id, camera] : solved->model.cameras) {
        EXPECT_NEAR(camera.params[1] / camera.params[0], 1.003, 1e-13) << solved->report.minimizer;
        EXPECT_GT(std::abs(camera.params[0] - start.cameras.at(camera_id).params[0]), 1e-3);  // It moved.
      }
    }
    options.refine_cameras.aspect_ratio = true;
    EXPECT_EQ(Solve(options, BundleMinimizer::kSchurLm, start).report.num_parameters, ours.report.num_parameters + 1);
  }
}

// The mapper's setting: a robust loss (through Ceres's Corrector), a fixed
// image, fixed points; both take the same number of iterations. (With the
// principal point refined too, or two perturbed images held, this survey
// converges so slowly that both stop at the iteration limit, at costs equal
// to 16 digits.)
TEST(SchurLm, RobustLossAndFixedBlocks) {
  bench::BundleProblemOptions problem = SmallProblem(CameraModelId::kSimpleRadial);
  problem.num_images = 12;
  Reconstruction start = PerturbedStart(problem);
  // Outliers, so that the loss bends.
  size_t n = 0;
  for (auto& [image_id, image] : start.images) {
    for (Point2D& point2D : image.points2D) {
      if (++n % 25 == 0) point2D.xy += Eigen::Vector2d(6, -4);
    }
  }
  for (const BundleLoss loss : {BundleLoss::kSoftL1, BundleLoss::kCauchy, BundleLoss::kHuber}) {
    SCOPED_TRACE(BundleLossName(loss));
    BundleAdjustmentOptions options;
    options.loss = loss;
    options.refine_cameras = {true, false, true};
    options.fixed_image_ids = {2};
    for (auto it = start.points3D.begin(); options.fixed_point3D_ids.size() < 40; ++it) {
      options.fixed_point3D_ids.insert(it->first);
    }
    const Solved ceres = Solve(options, BundleMinimizer::kCeres, start);
    const Solved ours = Solve(options, BundleMinimizer::kSchurLm, start);
    ExpectSameOptimum(ceres, ours, 1e-10, 1e-6);
    EXPECT_EQ(ours.report.num_iterations, ceres.report.num_iterations);
    for (const image_t id : {2u}) {
      EXPECT_EQ(ours.model.images.at(id).cam_from_world.translation, start.images.at(id).cam_from_world.translation);
    }
    for (const point3D_t id : options.fixed_point3D_ids) {
      EXPECT_EQ(ours.model.points3D.at(id).xyz, start.points3D.at(id).xyz);
    }
  }
}

// Local mode (constant neighbours, a camera shared with them), and one
// camera per image (Ceres then uses image blocks; ours keeps pose blocks).
TEST(SchurLm, LocalModeAndOneCameraPerImage) {
  {
    SCOPED_TRACE("local");
    bench::BundleProblemOptions problem = SmallProblem(CameraModelId::kPinhole);
    problem.num_images = 16;
    const Reconstruction start = PerturbedStart(problem);
    BundleAdjustmentOptions options = Tight({});
    options.local_image_ids = {6, 7, 8};
    const Solved ceres = Solve(options, BundleMinimizer::kCeres, start);
    const Solved ours = Solve(options, BundleMinimizer::kSchurLm, start);
    ExpectSameOptimum(ceres, ours, 1e-10, 1e-6);
    for (const auto& [image_id, image] : start.images) {
      const bool moved = ours.model.images.at(image_id).cam_from_world.translation != image.cam_from_world.translation;
      EXPECT_EQ(moved, image_id >= 6 && image_id <= 8) << "image " << image_id;
    }
  }
  {
    SCOPED_TRACE("one camera per image");
    bench::BundleProblemOptions problem = SmallProblem(CameraModelId::kSimpleRadial);
    problem.shared_camera = false;
    const Reconstruction start = PerturbedStart(problem);
    const BundleAdjustmentOptions options = Tight({});
    const Solved ceres = Solve(options, BundleMinimizer::kCeres, start);
    const Solved ours = Solve(options, BundleMinimizer::kSchurLm, start);
    ASSERT_TRUE(ours.report.success) << ours.report.message;
    EXPECT_NEAR(ours.report.final_cost, ceres.report.final_cost, 1e-10 * ceres.report.final_cost);
    // Ceres holds the first image by a residual, ours by a constant block:
    // 6 parameters fewer.
    EXPECT_EQ(ours.report.num_parameters + 6, ceres.report.num_parameters);
    EXPECT_EQ(ours.model.images.begin()->second.cam_from_world.translation,
              start.images.begin()->second.cam_from_world.translation);
  }
}

// The same bytes for 1, 2 and 5 threads; the mapper's tolerances.
TEST(SchurLm, ByteIdenticalForAnyThreadCount) {
  bench::BundleProblemOptions problem = SmallProblem(CameraModelId::kOpenCV);
  problem.num_images = 25;
  const Reconstruction start = PerturbedStart(problem);
  BundleAdjustmentOptions options;
  options.loss = BundleLoss::kSoftL1;
  options.function_tolerance = 1e-5;
  options.minimizer = BundleMinimizer::kSchurLm;
  std::vector<Solved> runs;
  for (const int threads : {1, 2, 5}) {
    options.num_threads = threads;
    runs.push_back({{}, start});
    runs.back().report = BundleAdjust(options, &runs.back().model);
    ASSERT_TRUE(runs.back().report.success) << runs.back().report.message;
  }
  for (size_t i = 1; i < runs.size(); ++i) {
    std::vector<std::string> differences;
    EXPECT_TRUE(ReconstructionsEqual(runs[0].model, runs[i].model, 0, &differences))
        << (differences.empty() ? "" : differences.front());
    EXPECT_EQ(runs[0].report.final_cost, runs[i].report.final_cost);
    EXPECT_EQ(runs[0].report.num_iterations, runs[i].report.num_iterations);
  }
}

// Observation weights (BundleAdjustmentOptions::point2D_weights): every
// third keypoint 8 times noisier (4 px), weighted 1/8. Both minimizers reach
// the same optimum, and it is the better estimate: the maximum-likelihood one.
TEST(SchurLm, WeightsGiveTheMaximumLikelihoodEstimateOnBothMinimizers) {
  bench::BundleProblemOptions problem = SmallProblem(CameraModelId::kSimpleRadial);
  problem.orbit = true;  // An object-centred capture, as BundleConvergence's.
  problem.num_images = 12;
  problem.points_per_image = 1000;
  const bench::BundleProblem truth = bench::MakeBundleProblem(problem);
  Reconstruction start = truth.truth;
  bench::PerturbBundleProblem(problem.seed + 1, truth.extent, 1.0, 0.02, 0.01, 0.01, &start);
  auto rng = test::TestRng();
  std::normal_distribution<double> noise(0.0, 4.0);
  std::map<image_t, std::vector<double>> weights;
  for (auto& [image_id, image] : start.images) {
    std::vector<double>& w = weights[image_id];
    for (size_t k = 0; k < image.points2D.size(); ++k) {
      const bool noisy = k % 3 == 0;
      if (noisy) image.points2D[k].xy += test::DrawVector2(noise, rng);
      w.push_back(noisy ? 1.0 / 8 : 1.0);
    }
  }
  BundleAdjustmentOptions options = Tight({});
  options.refine_cameras = {true, false, true};
  const Solved unweighted = Solve(options, BundleMinimizer::kSchurLm, start);
  options.point2D_weights = &weights;
  const Solved ceres = Solve(options, BundleMinimizer::kCeres, start);
  const Solved ours = Solve(options, BundleMinimizer::kSchurLm, start);
  ExpectSameOptimum(ceres, ours, 1e-10, 1e-6);
  ASSERT_TRUE(unweighted.report.success);
  const std::vector<double> weighted_errors = bench::AlignedRotationErrorsDeg(truth.truth, ours.model);
  const std::vector<double> unweighted_errors = bench::AlignedRotationErrorsDeg(truth.truth, unweighted.model);
  const double weighted_max = *std::max_element(weighted_errors.begin(), weighted_errors.end());
  const double unweighted_max = *std::max_element(unweighted_errors.begin(), unweighted_errors.end());
  EXPECT_LT(weighted_max, 0.7 * unweighted_max) << weighted_max << " vs " << unweighted_max;
  // The reported RMS stays in unweighted pixels: the noisy third dominates it.
  EXPECT_GT(ours.report.final_rms_px, 1.5);
  // Weights of 1 are no weights, to the byte.
  for (auto& [image_id, w] : weights) std::fill(w.begin(), w.end(), 1.0);
  const Solved ones = Solve(options, BundleMinimizer::kSchurLm, start);
  std::vector<std::string> differences;
  EXPECT_TRUE(ReconstructionsEqual(ones.model, unweighted.model, 0, &differences))
      << (differences.empty() ? "" : differences.front());
  // A weight that is not positive is a programmer error.
  weights.begin()->second[0] = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

// Beyond Ceres's dense limit our minimizer still takes the problem (to
// kMaxSchurLmImages) and reaches Ceres's optimum (sparse_schur there);
// beyond that, and with a sparse solver asked for, it goes to Ceres.
TEST(SchurLm, ProblemsUpToItsLimitThenCeres) {
  bench::BundleProblemOptions problem = SmallProblem(CameraModelId::kSimpleRadial);
  problem.num_images = BundleAdjustmentOptions::kMaxDenseImages + 10;
  problem.points_per_image = 100;
  const Reconstruction start = PerturbedStart(problem);
  BundleAdjustmentOptions options = Tight({});
  options.refine_cameras = {false, false, false};
  const Solved ceres = Solve(options, BundleMinimizer::kCeres, start);
  const Solved ours = Solve(options, BundleMinimizer::kSchurLm, start);
  EXPECT_EQ(ceres.report.linear_solver, "sparse_schur");
  EXPECT_EQ(ours.report.linear_solver, "dense_schur");
  ExpectSameOptimum(ceres, ours, 1e-10, 1e-6);
  options.linear_solver = BundleLinearSolver::kSparseSchur;
  EXPECT_EQ(Solve(options, BundleMinimizer::kSchurLm, start).report.minimizer, "ceres");

  problem.num_images = BundleAdjustmentOptions::kMaxSchurLmImages + 1;
  problem.points_per_image = 20;
  Reconstruction large = PerturbedStart(problem);
  options = {};
  options.minimizer = BundleMinimizer::kSchurLm;
  options.max_num_iterations = 3;
  const BundleAdjustmentReport report = BundleAdjust(options, &large);
  EXPECT_TRUE(report.success) << report.message;
  EXPECT_EQ(report.minimizer, "ceres");
  EXPECT_NE(report.linear_solver, "dense_schur");
}

// A point at depth 0 in a camera cannot be projected: the first evaluation
// fails, the solve reports failure, and the model is untouched.
TEST(SchurLm, UnprojectablePointFailsCleanly) {
  Reconstruction start = PerturbedStart(SmallProblem(CameraModelId::kPinhole));
  Point3D& point3D = start.points3D.begin()->second;
  Image& image = start.images.at(point3D.track.front().image_id);
  image.cam_from_world = Rigid3d();
  point3D.xyz = Eigen::Vector3d(0.3, 0.2, 0.0);
  const Reconstruction copy = start;
  BundleAdjustmentOptions options;
  options.minimizer = BundleMinimizer::kSchurLm;
  const BundleAdjustmentReport report = BundleAdjust(options, &start);
  EXPECT_FALSE(report.success);
  EXPECT_EQ(report.termination, "failure");
  EXPECT_EQ(report.minimizer, "schur_lm");
  std::vector<std::string> differences;
  EXPECT_TRUE(ReconstructionsEqual(copy, start, 0, &differences)) << (differences.empty() ? "" : differences.front());
}

// A problem with nothing free: no step, no crash.
TEST(SchurLm, NothingFree) {
  const Reconstruction start = PerturbedStart(SmallProblem(CameraModelId::kPinhole));
  BundleAdjustmentOptions options;
  options.minimizer = BundleMinimizer::kSchurLm;
  options.refine_poses = false;
  options.refine_points = false;
  options.refine_cameras = {false, false, false};
  Reconstruction estimate = start;
  const BundleAdjustmentReport report = BundleAdjust(options, &estimate);
  EXPECT_TRUE(report.success) << report.message;
  EXPECT_EQ(report.num_parameters, 0u);
  EXPECT_EQ(report.num_iterations, 0);
  EXPECT_EQ(report.final_cost, report.initial_cost);
  for (const auto& [point3D_id, point3D] : start.points3D) EXPECT_EQ(estimate.points3D.at(point3D_id).xyz, point3D.xyz);
  for (const auto& [camera_id, camera] : start.cameras) EXPECT_EQ(estimate.cameras.at(camera_id).params, camera.params);
}

}  // namespace
}  // namespace mvg
