// Uncalibrated resection (DLT + RQ) and Zhang's planar calibration,
// against ground truth and cv::calibrateCamera.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "lib/solvers/calibration.h"
#include "lib/solvers/resection.h"
#include "tests/solvers/opencv_util.h"
#include "tests/solvers/synthetic.h"

namespace mvg {
namespace {

using test::kExactTolerance;

Eigen::Matrix3d RandomK(std::mt19937_64& rng, bool with_skew) {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = test::Uniform(rng, 500, 2000);
  K(1, 1) = K(0, 0) * test::Uniform(rng, 0.9, 1.1);
  K(0, 1) = with_skew ? test::Uniform(rng, -5, 5) : 0.0;
  K(0, 2) = test::Uniform(rng, 300, 700);
  K(1, 2) = test::Uniform(rng, 200, 500);
  return K;
}

double RelativeMatrixError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / b.norm();
}

TEST(ResectionDlt, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 3000;
  int found = 0;
  for (int i = 0; i < kInstances; ++i) {
    const Eigen::Matrix3d K = RandomK(rng, true);
    const auto p = test::RandomAbsolutePose(rng, 6 + i % 15);
    std::vector<Eigen::Vector2d> px;
    for (const auto& x : p.x) px.push_back((K * x.homogeneous()).hnormalized());
    Eigen::Matrix3x4d P;
    ASSERT_TRUE(ResectionDlt(px, p.points3D_in_world, &P));
    EXPECT_NEAR(P.norm(), 1.0, 1e-12);
    EXPECT_GT(P.leftCols<3>().determinant(), 0);
    for (size_t k = 0; k < px.size(); ++k) {
      EXPECT_LT(((P * p.points3D_in_world[k].homogeneous()).hnormalized() - px[k]).norm(), 1e-5);
    }
    Eigen::Matrix3d K_est;
    Rigid3d pose;
    ASSERT_TRUE(DecomposeProjectionMatrix(P, &K_est, &pose));
    if (RelativeMatrixError(K_est, K) < kExactTolerance && test::PoseDistance(pose, p.cam_from_world) < kExactTolerance) {
      ++found;
    }
  }
  test::PrintRate("ResectionDlt + DecomposeProjectionMatrix exact (6..20 points)", found, kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
}

TEST(DecomposeProjectionMatrix, RecoversFactorsForAnyScaleAndSign) {
  auto rng = test::TestRng();
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Matrix3d K = RandomK(rng, true);
    const Rigid3d cam_from_world = test::RandomRigid3d(rng, 5);
    const double scale = (i % 2 ? -1 : 1) * test::Uniform(rng, 1e-3, 1e3);
    const Eigen::Matrix3x4d P = scale * K * cam_from_world.ToMatrix();
    Eigen::Matrix3d K_est;
    Rigid3d pose;
    ASSERT_TRUE(DecomposeProjectionMatrix(P, &K_est, &pose));
    EXPECT_LT(RelativeMatrixError(K_est, K), 1e-12);
    EXPECT_GT(K_est(0, 0), 0);
    EXPECT_GT(K_est(1, 1), 0);
    EXPECT_EQ(K_est(2, 2), 1.0);
    EXPECT_NEAR(pose.rotation.toRotationMatrix().determinant(), 1.0, 1e-12);
    EXPECT_LT(test::PoseDistance(pose, cam_from_world), 1e-10);
  }
  Eigen::Matrix3d K;
  Rigid3d pose;
  EXPECT_FALSE(DecomposeProjectionMatrix(Eigen::Matrix3x4d::Zero(), &K, &pose));
  Eigen::Matrix3x4d singular = Eigen::Matrix3x4d::Identity();
  singular(2, 2) = 0;
  EXPECT_FALSE(DecomposeProjectionMatrix(singular, &K, &pose));
  EXPECT_FALSE(DecomposeProjectionMatrix(Eigen::Matrix3x4d::Constant(std::nan("")), &K, &pose));
}

TEST(ResectionDlt, DegenerateInputIsRejected) {
  auto rng = test::TestRng();
  Eigen::Matrix3x4d P;
  const auto p = test::RandomAbsolutePose(rng, 10);
  EXPECT_FALSE(ResectionDlt({p.x.begin(), p.x.begin() + 5}, {p.points3D_in_world.begin(), p.points3D_in_world.begin() + 5}, &P));
  const auto planar = test::RandomAbsolutePose(rng, 10, 0, true);
  EXPECT_FALSE(ResectionDlt(planar.x, planar.points3D_in_world, &P));
  EXPECT_FALSE(ResectionDlt(std::vector<Eigen::Vector2d>(10, p.x[0]), p.points3D_in_world, &P));
  auto nan = p.points3D_in_world;
  nan[7].x() = std::nan("");
  EXPECT_FALSE(ResectionDlt(p.x, nan, &P));
}

// A 9 x 7 target with 3 cm squares viewed from 0.4..1.2 m with up to 50
// degrees of tilt.
struct ZhangProblem {
  Eigen::Matrix3d K;
  std::vector<Rigid3d> cams_from_target;
  std::vector<std::vector<Eigen::Vector2d>> image_points, target_points;
};

ZhangProblem RandomZhang(std::mt19937_64& rng, int num_views, bool with_skew, double noise_px = 0) {
  ZhangProblem z;
  z.K = RandomK(rng, with_skew);
  std::vector<Eigen::Vector2d> target;
  for (int r = 0; r < 7; ++r) {
    for (int c = 0; c < 9; ++c) target.emplace_back(0.03 * c, 0.03 * r);
  }
  const Eigen::Vector3d center(0.12, 0.09, 0);
  std::normal_distribution<double> normal(0.0, noise_px);
  while (static_cast<int>(z.cams_from_target.size()) < num_views) {
    const Eigen::Vector2d tilt_axis_xy = test::UniformVector2(rng, {-1, -1}, {1, 1});
    const Eigen::Vector3d tilt_axis(tilt_axis_xy.x(), tilt_axis_xy.y(), 0);
    const double tilt_deg = test::Uniform(rng, 10, 50), spin = test::Uniform(rng, -M_PI, M_PI);  // gcc's order (tests/test_util.h)
    const Eigen::Quaterniond R = Eigen::Quaterniond(Eigen::AngleAxisd(spin, Eigen::Vector3d::UnitZ())) *
                                 Eigen::Quaterniond(Eigen::AngleAxisd(DegToRad(tilt_deg), tilt_axis.normalized()));
    const Eigen::Vector3d t =
        test::UniformVector3(rng, {-0.05, -0.05, 0.4}, {0.05, 0.05, 1.2}) - R * center;
    const Rigid3d cam_from_target(R, t);
    std::vector<Eigen::Vector2d> px;
    bool ok = true;
    for (const auto& xy : target) {
      const Eigen::Vector3d X = cam_from_target * Eigen::Vector3d(xy.x(), xy.y(), 0);
      if (X.z() < 0.1) ok = false;
      px.push_back((z.K * X).hnormalized() + (noise_px > 0 ? test::DrawVector2(normal, rng) : Eigen::Vector2d::Zero()));
    }
    if (!ok) continue;
    z.cams_from_target.push_back(cam_from_target);
    z.image_points.push_back(px);
    z.target_points.push_back(target);
  }
  return z;
}

TEST(CalibrateZhang, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  struct Case {
    int views;
    bool skew_in_truth, zero_skew;
  };
  for (const Case c : {Case{3, true, false}, Case{5, true, false}, Case{3, false, true}, Case{2, false, true}}) {
    constexpr int kInstances = 1000;
    int found = 0;
    for (int i = 0; i < kInstances; ++i) {
      const auto z = RandomZhang(rng, c.views, c.skew_in_truth);
      Eigen::Matrix3d K;
      std::vector<Rigid3d> poses;
      ASSERT_TRUE(CalibrateZhang(z.image_points, z.target_points, &K, &poses, c.zero_skew));
      ASSERT_EQ(poses.size(), static_cast<size_t>(c.views));
      if (c.zero_skew) EXPECT_EQ(K(0, 1), 0.0);
      bool ok = RelativeMatrixError(K, z.K) < kExactTolerance;
      for (int v = 0; v < c.views; ++v) ok = ok && test::PoseDistance(poses[v], z.cams_from_target[v]) < kExactTolerance;
      if (ok) ++found;
    }
    test::PrintRate("CalibrateZhang exact, " + std::to_string(c.views) + " views" +
                        (c.zero_skew ? ", zero skew" : ", free skew"), found, kInstances);
    EXPECT_GE(found, 0.999 * kInstances);
  }
}

TEST(CalibrateZhang, AgreesWithOpenCVAndDegradesWithNoise) {
  auto rng = test::TestRng();
  int agreed = 0;
  constexpr int kCompared = 30;
  for (int i = 0; i < kCompared; ++i) {
    const auto z = RandomZhang(rng, 4, false);
    Eigen::Matrix3d K;
    std::vector<Rigid3d> poses;
    ASSERT_TRUE(CalibrateZhang(z.image_points, z.target_points, &K, &poses));
    std::vector<std::vector<cv::Point3f>> object(4);
    std::vector<std::vector<cv::Point2f>> image(4);
    for (int v = 0; v < 4; ++v) {
      for (size_t k = 0; k < z.target_points[v].size(); ++k) {
        object[v].emplace_back(z.target_points[v][k].x(), z.target_points[v][k].y(), 0.f);
        image[v].emplace_back(z.image_points[v][k].x(), z.image_points[v][k].y());
      }
    }
    cv::Mat K_cv, dist;
    std::vector<cv::Mat> rvecs, tvecs;
    cv::calibrateCamera(object, image, cv::Size(1000, 800), K_cv, dist, rvecs, tvecs,
                        cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3);
    // OpenCV takes float points, so agreement is at float precision.
    if (RelativeMatrixError(K, test::FromCv<3, 3>(K_cv)) < 1e-4) ++agreed;
  }
  std::printf("[info] OpenCV calibrateCamera agreement %d / %d\n", agreed, kCompared);
  EXPECT_GE(agreed, kCompared - 1);
  const double levels[2] = {0.5, 1.0};
  double med[2];
  for (int l = 0; l < 2; ++l) {
    std::vector<double> err;
    for (int i = 0; i < 300; ++i) {
      const auto z = RandomZhang(rng, 5, false, levels[l]);
      Eigen::Matrix3d K;
      std::vector<Rigid3d> poses;
      if (CalibrateZhang(z.image_points, z.target_points, &K, &poses)) err.push_back(std::abs(K(0, 0) - z.K(0, 0)) / z.K(0, 0));
    }
    med[l] = test::Median(err);
    std::printf("[noise] %.1f px, 5 views: CalibrateZhang median relative focal error %.5f\n", levels[l], med[l]);
  }
  EXPECT_GT(med[1] / med[0], 1.4);
  EXPECT_LT(med[1] / med[0], 3.0);
  EXPECT_LT(med[1], 0.05);
}

TEST(CalibrateZhang, DegenerateInputIsRejected) {
  auto rng = test::TestRng();
  const auto z = RandomZhang(rng, 3, true);
  Eigen::Matrix3d K;
  std::vector<Rigid3d> poses;
  // Two views need the zero-skew constraint; one view is never enough.
  EXPECT_FALSE(CalibrateZhang({z.image_points[0], z.image_points[1]}, {z.target_points[0], z.target_points[1]}, &K, &poses, false));
  EXPECT_FALSE(CalibrateZhang({z.image_points[0]}, {z.target_points[0]}, &K, &poses, true));
  // Too few points in a view, mismatched sizes.
  auto few = z.image_points;
  auto few_target = z.target_points;
  few[1].resize(3);
  few_target[1].resize(3);
  EXPECT_FALSE(CalibrateZhang(few, few_target, &K, &poses, true));
  few_target[1].resize(4);
  EXPECT_FALSE(CalibrateZhang(few, few_target, &K, &poses, true));
  // Pure translation of a fronto-parallel target: every view gives the same
  // constraints, B is not determined.
  std::vector<std::vector<Eigen::Vector2d>> image, target;
  for (int v = 0; v < 4; ++v) {
    const Rigid3d cam_from_target(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.01 * v, -0.02 * v, 0.5 + 0.1 * v));
    std::vector<Eigen::Vector2d> px;
    for (const auto& xy : z.target_points[0]) px.push_back((z.K * (cam_from_target * Eigen::Vector3d(xy.x(), xy.y(), 0))).hnormalized());
    image.push_back(px);
    target.push_back(z.target_points[0]);
  }
  EXPECT_FALSE(CalibrateZhang(image, target, &K, &poses, true));
  EXPECT_FALSE(CalibrateZhang(image, target, &K, &poses, false));
  // NaN.
  auto nan = z.image_points;
  nan[2][5].y() = std::nan("");
  EXPECT_FALSE(CalibrateZhang(nan, z.target_points, &K, &poses, true));
}

}  // namespace
}  // namespace mvg
