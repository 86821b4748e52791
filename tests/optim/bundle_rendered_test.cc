// The acceptance test of bundle adjustment on the rig's ground truth: a
// mvg-render model (builtin scene, orbit) with its exact projections, 0.5 px
// of noise added to them, poses perturbed by 1 degree and 2% of the scene
// extent, points by 1%, focal lengths by 1% and distortion zeroed; the
// adjustment with focal length and distortion refined must bring every
// rotation back within 0.01 degree of the truth after a similarity alignment.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "bench/bundle_problem.h"
#include "lib/geometry/rotation.h"
#include "lib/io/colmap_model.h"
#include "lib/optim/bundle_adjustment.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

constexpr double kMaxRotationErrorDeg = 0.01;  // The bar.
constexpr double kNoisePx = 0.5;

// Diagonal of the points' bounding box.
double Extent(const Reconstruction& reconstruction) {
  Eigen::AlignedBox3d box;
  for (const auto& [point3D_id, point3D] : reconstruction.points3D) box.extend(point3D.xyz);
  return box.diagonal().norm();
}


struct RenderedCase {
  const char* camera_model;
  const char* camera_params;
};

class BundleOnRenderedTruth : public testing::TestWithParam<RenderedCase> {};

TEST_P(BundleOnRenderedTruth, ConvergesToRotationErrorsBelowBar) {
  const std::string dir = test::MakeTempDir();
  const auto render = test::RunCommand(test::ToolPath("render") + " -q --trajectory random --views 12 --image-size 1280x960 --supersample 1 " +
                                       "--points-per-view 1500 --seed 3 --camera-model " + GetParam().camera_model +
                                       " --camera-params " + GetParam().camera_params + " --out " + dir + "/render");
  ASSERT_EQ(render.exit_code, 0) << render.err;
  Reconstruction truth;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(dir + "/render/gt", &truth, &error)) << error;
  // The rig writes every surface sample it saw: keep the points seen three
  // times or more, so each one constrains the poses.
  std::vector<point3D_t> sparse;
  for (const auto& [point3D_id, point3D] : truth.points3D) {
    if (point3D.track.size() < 3) sparse.push_back(point3D_id);
  }
  for (const point3D_t point3D_id : sparse) truth.DeletePoint3D(point3D_id);
  ASSERT_GE(truth.points3D.size(), 1000u);

  Reconstruction start = truth;
  std::mt19937_64 rng = test::TestRng();
  std::normal_distribution<double> noise(0.0, kNoisePx);
  for (auto& [image_id, image] : start.images) {
    for (Point2D& point2D : image.points2D) point2D.xy += test::DrawVector2(noise, rng);
  }
  const Reconstruction noisy = start;
  bench::PerturbBundleProblem(11, Extent(truth), 1.0, 0.02, 0.01, 0.01, &start);
  const std::vector<double> start_errors = bench::AlignedRotationErrorsDeg(truth, start);
  const double start_error = *std::max_element(start_errors.begin(), start_errors.end());
  ASSERT_GT(start_error, 0.5);

  BundleAdjustmentOptions options;
  options.refine_cameras = {true, false, true};  // Focal length and distortion, as COLMAP's default.
  Reconstruction estimate = start;
  const BundleAdjustmentReport report = BundleAdjust(options, &estimate);
  ASSERT_TRUE(report.success) << report.message;
  EXPECT_TRUE(report.converged) << report.message;
  const std::vector<double> errors = bench::AlignedRotationErrorsDeg(truth, estimate);
  const double max_error = *std::max_element(errors.begin(), errors.end());
  EXPECT_LT(max_error, kMaxRotationErrorDeg) << "from " << start_error << " deg";
  // The maximum-likelihood oracle: the same adjustment started from the
  // truth (on the same noisy observations) finds the optimum the noise
  // allows; from the perturbed start we must reach that same optimum, which
  // costs no more than the truth itself.
  Reconstruction oracle = truth;
  for (auto& [image_id, image] : oracle.images) image.points2D = noisy.images.at(image_id).points2D;
  const BundleAdjustmentReport oracle_report = BundleAdjust(options, &oracle);
  ASSERT_TRUE(oracle_report.success) << oracle_report.message;
  EXPECT_LE(oracle_report.final_cost, oracle_report.initial_cost);
  EXPECT_NEAR(report.final_cost, oracle_report.final_cost, 1e-6 * oracle_report.final_cost);
  const std::vector<double> from_oracle = bench::AlignedRotationErrorsDeg(oracle, estimate);
  EXPECT_LT(*std::max_element(from_oracle.begin(), from_oracle.end()), 1e-4);
  std::printf("%s: max rotation error %.5f deg (from %.3f), RMS %.3f px, %d iterations\n", GetParam().camera_model,
              max_error, start_error, report.final_rms_px, report.num_iterations);
}

INSTANTIATE_TEST_SUITE_P(Models, BundleOnRenderedTruth,
                         testing::Values(RenderedCase{"PINHOLE", "1100,1100,640,480"},
                                         RenderedCase{"OPENCV", "1100,1100,640,480,-0.1,0.02,0.001,-0.001"},
                                         RenderedCase{"OPENCV_FISHEYE", "700,700,640,480,0.03,-0.01,0.002,-0.0003"}),
                         [](const testing::TestParamInfo<RenderedCase>& info) {
                           std::string name = info.param.camera_model;
                           name.erase(std::remove(name.begin(), name.end(), '_'), name.end());
                           return name;
                         });

}  // namespace
}  // namespace mvg
