// The estimator adaptors inside LoRansac on synthetic data with outliers.
#include "lib/robust/estimators.h"

#include <gtest/gtest.h>

#include "lib/geometry/rotation.h"
#include "lib/robust/ransac.h"
#include "lib/solvers/essential.h"
#include "tests/robust/synthetic.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

struct Rays {
  std::vector<Eigen::Vector3d> r1, r2;
  std::vector<Eigen::Vector2d> p1, p2;
};

Rays ToRays(const synthetic::TwoViewProblem& problem) {
  Rays rays;
  for (size_t i = 0; i < problem.matches.size(); ++i) {
    rays.p1.push_back(problem.keypoints1[i]);
    rays.p2.push_back(problem.keypoints2[i]);
    rays.r1.push_back(problem.camera1.CamFromImg(problem.keypoints1[i]));
    rays.r2.push_back(problem.camera2.CamFromImg(problem.keypoints2[i]));
  }
  return rays;
}

size_t CountAgreement(const std::vector<char>& mask, const std::vector<char>& truth, size_t* false_positives) {
  size_t found = 0;
  *false_positives = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i] && truth[i]) ++found;
    if (mask[i] && !truth[i]) ++*false_positives;
  }
  return found;
}

TEST(EssentialEstimators, RecoverPoseWithHalfOutliers) {
  auto rng = test::TestRng();
  for (int rep = 0; rep < 5; ++rep) {
    const auto problem = synthetic::MakeTwoViewProblem(rng, 400, 0.5, 0.5);
    const Rays rays = ToRays(problem);
    RansacOptions options;
    options.max_error = 2.0 / 500;
    options.random_seed = rep;
    const auto r5 = LoRansac<EssentialMatrix5PointEstimator, EssentialMatrix8PointEstimator>(options).Estimate(rays.r1, rays.r2);
    const auto r8 = LoRansac<EssentialMatrix8PointEstimator>(options).Estimate(rays.r1, rays.r2);
    for (const auto* report : {&r5, &r8}) {
      ASSERT_TRUE(report->success);
      size_t fp = 0;
      EXPECT_GE(CountAgreement(report->inlier_mask, problem.is_inlier, &fp), 190u);
      EXPECT_LE(fp, 10u);
      Rigid3d pose;
      ASSERT_GT(RelativePoseFromEssential(report->model, rays.r1, rays.r2, &pose, nullptr), 0);
      // The raw RANSAC model (no refinement).
      EXPECT_LT(RotationErrorDeg(pose.rotation, problem.cam2_from_cam1.rotation), 2.0);
      EXPECT_LT(AngleBetweenDeg(pose.translation, problem.cam2_from_cam1.translation), 3);
    }
    // The 5-point sampler needs far fewer trials than the 8-point one.
    EXPECT_LT(r5.num_trials, r8.num_trials);
  }
}

TEST(FundamentalAndHomographyEstimators, InliersFound) {
  auto rng = test::TestRng();
  const auto problem = synthetic::MakeTwoViewProblem(rng, 300, 0.4, 0.5);
  const Rays rays = ToRays(problem);
  RansacOptions options;
  options.max_error = 2.0;
  const auto f = LoRansac<FundamentalMatrix7PointEstimator, FundamentalMatrix8PointEstimator>(options).Estimate(rays.p1, rays.p2);
  ASSERT_TRUE(f.success);
  size_t fp = 0;
  EXPECT_GE(CountAgreement(f.inlier_mask, problem.is_inlier, &fp), 170u);
  EXPECT_LE(fp, 15u);
  EXPECT_NEAR(f.model.norm(), 1, 1e-9);

  // A plane: x2 = H x1 exactly, 40% outliers.
  Eigen::Matrix3d H;
  H << 0.9, 0.1, 20, -0.05, 1.1, -10, 1e-4, 2e-4, 1;
  std::vector<Eigen::Vector2d> a, b;
  std::vector<char> truth;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d x = test::UniformVector2(rng, {0, 0}, {640, 480});
    const bool inlier = i % 5 >= 2;
    a.push_back(x);
    b.push_back(inlier ? Eigen::Vector2d((H * x.homogeneous()).hnormalized() + synthetic::PixelNoise(rng, 0.3))
                       : test::UniformVector2(rng, {0, 0}, {640, 480}));
    truth.push_back(inlier);
  }
  const auto h = LoRansac<HomographyEstimator>(options).Estimate(a, b);
  ASSERT_TRUE(h.success);
  EXPECT_GE(CountAgreement(h.inlier_mask, truth, &fp), 118u);
  EXPECT_LE(fp, 2u);
}

TEST(PnPEstimators, RecoverPoseWithOutliers) {
  auto rng = test::TestRng();
  for (double outliers : {0.0, 0.3, 0.6}) {
    const auto problem = synthetic::MakePnPProblem(rng, 300, outliers, 1.0);
    std::vector<Eigen::Vector3d> rays;
    for (const auto& xy : problem.points2D) rays.push_back(problem.camera.CamFromImg(xy));
    RansacOptions options;
    options.max_error = 4.0 / 500;
    const auto p3p = LoRansac<P3PEstimator, EPnPEstimator>(options).Estimate(rays, problem.points3D);
    const auto epnp = LoRansac<EPnPEstimator>(options).Estimate(rays, problem.points3D);
    const auto dlt = LoRansac<DltPnPEstimator>(options).Estimate(rays, problem.points3D);
    for (const auto* report : {&p3p, &epnp, &dlt}) {
      ASSERT_TRUE(report->success) << outliers;
      EXPECT_LT(RotationErrorDeg(report->model.rotation, problem.cam_from_world.rotation), 0.5) << outliers;
      size_t fp = 0;
      EXPECT_GE(CountAgreement(report->inlier_mask, problem.is_inlier, &fp), size_t(0.95 * 300 * (1 - outliers)))
          << (report == &p3p ? "p3p" : report == &epnp ? "epnp" : "dlt") << " at " << outliers;
    }
  }
}

TEST(Residuals, SampsonAndReprojectionAreZeroAtTruth) {
  auto rng = test::TestRng();
  const auto problem = synthetic::MakeTwoViewProblem(rng, 50, 0.0, 0.0);
  const Rays rays = ToRays(problem);
  std::vector<double> residuals;
  SampsonSquaredErrors(rays.r1, rays.r2, EssentialFromRelativePose(problem.cam2_from_cam1), &residuals);
  for (double r : residuals) EXPECT_LT(r, 1e-20);
  // A point behind the camera is an outlier, whatever its projection.
  std::vector<double> pnp;
  PnPSquaredErrors({Eigen::Vector3d(0, 0, 1)}, {Eigen::Vector3d(0, 0, -5)}, Rigid3d(), &pnp);
  EXPECT_EQ(pnp[0], std::numeric_limits<double>::max());
}

}  // namespace
}  // namespace mvg
