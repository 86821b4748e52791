// Absolute pose: P3P (+ 4th-point selection), EPnP, DLT PnP.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>

#include "lib/solvers/pose.h"
#include "tests/solvers/opencv_util.h"
#include "tests/solvers/synthetic.h"

namespace mvg {
namespace {

using test::kExactTolerance;

double MinPoseDistance(const std::vector<Rigid3d>& poses, const Rigid3d& truth) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& pose : poses) best = std::min(best, test::PoseDistance(pose, truth));
  return best;
}

std::array<Eigen::Vector3d, 3> First3(const std::vector<Eigen::Vector3d>& v) { return {v[0], v[1], v[2]}; }

// Every solution explains its correspondences: positive depth, ray angle ~0.
void ExpectConsistent(const Rigid3d& pose, const test::AbsolutePoseProblem& p, int n, double max_angle_deg) {
  ASSERT_TRUE(pose.AllFinite());
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d X = pose * p.points3D_in_world[k];
    EXPECT_GT(X.dot(p.rays_in_cam[k]), 0);
    EXPECT_LT(AngleBetweenDeg(X, p.rays_in_cam[k]), max_angle_deg);
  }
}

TEST(P3P, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 10000;
  int found = 0, selected = 0, total = 0;
  std::vector<Rigid3d> poses;
  for (int i = 0; i < kInstances; ++i) {
    const auto p = test::RandomAbsolutePose(rng, 4);
    const int num = P3P(First3(p.rays_in_cam), First3(p.points3D_in_world), &poses);
    EXPECT_LE(num, 4);
    total += num;
    for (const auto& pose : poses) ExpectConsistent(pose, p, 3, 1e-6);
    if (MinPoseDistance(poses, p.cam_from_world) < kExactTolerance) ++found;
    const int best = SelectPoseByFourthPoint(poses, p.rays_in_cam[3], p.points3D_in_world[3]);
    if (best >= 0 && test::PoseDistance(poses[best], p.cam_from_world) < kExactTolerance) ++selected;
  }
  test::PrintRate("P3P exact", found, kInstances);
  test::PrintRate("P3P + SelectPoseByFourthPoint exact", selected, kInstances);
  std::printf("[info] P3P mean solutions %.3f\n", double(total) / kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
  EXPECT_GE(selected, 0.998 * kInstances);
}

TEST(P3P, AgreesWithOpenCV) {
  auto rng = test::TestRng();
  std::vector<Rigid3d> poses;
  int compared = 0, agreed = 0;
  for (int i = 0; i < 500; ++i) {
    const auto p = test::RandomAbsolutePose(rng, 3);
    std::vector<cv::Mat> rvecs, tvecs;
    const int num_cv = cv::solveP3P(test::ToCv(p.points3D_in_world), test::ToCv(p.x),
                                    cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvecs, tvecs, cv::SOLVEPNP_P3P);
    P3P(First3(p.rays_in_cam), First3(p.points3D_in_world), &poses);
    for (int k = 0; k < num_cv; ++k) {
      cv::Mat R_cv;
      cv::Rodrigues(rvecs[k], R_cv);
      const Rigid3d pose_cv(Eigen::Matrix3d(test::FromCv<3, 3>(R_cv)), test::FromCv<3, 1>(tvecs[k]));
      ++compared;
      // OpenCV's Gao solver is less accurate than ours; 1e-5 is plenty to
      // say "the same solution".
      if (MinPoseDistance(poses, pose_cv) < 1e-5) ++agreed;
    }
  }
  std::printf("[info] OpenCV solveP3P agreement %d / %d (OpenCV solutions found among ours)\n", agreed, compared);
  EXPECT_GT(compared, 400);
  EXPECT_GE(agreed, 0.99 * compared);
}

TEST(P3P, DegenerateInputGivesNoSolution) {
  std::vector<Rigid3d> poses;
  const std::array<Eigen::Vector3d, 3> rays = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.1, 0, 1),
                                               Eigen::Vector3d(0, 0.1, 1)};
  const std::array<Eigen::Vector3d, 3> collinear = {Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(1, 0, 5),
                                                    Eigen::Vector3d(2, 0, 5)};
  const std::array<Eigen::Vector3d, 3> repeated = {Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0, 0, 5),
                                                   Eigen::Vector3d(0, 1, 5)};
  const std::array<Eigen::Vector3d, 3> good = {Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0.5, 0, 5),
                                               Eigen::Vector3d(0, 0.5, 5)};
  EXPECT_GE(P3P(rays, good, &poses), 1);
  EXPECT_EQ(P3P(rays, collinear, &poses), 0);
  EXPECT_EQ(P3P(rays, repeated, &poses), 0);
  const std::array<Eigen::Vector3d, 3> parallel = {rays[0], rays[0], rays[2]};
  EXPECT_EQ(P3P(parallel, good, &poses), 0);
  auto nan = rays;
  nan[1].x() = std::nan("");
  EXPECT_EQ(P3P(nan, good, &poses), 0);
  EXPECT_TRUE(poses.empty());
  EXPECT_EQ(SelectPoseByFourthPoint({}, rays[0], good[0]), -1);
}

TEST(EPnP, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  for (const bool planar : {false, true}) {
    for (const int n : {4, 5, 6, 10, 50}) {
      const int kInstances = 2000;
      int found = 0;
      std::vector<Rigid3d> poses;
      for (int i = 0; i < kInstances; ++i) {
        const auto p = test::RandomAbsolutePose(rng, n, 0, planar);
        ASSERT_EQ(EPnP(p.rays_in_cam, p.points3D_in_world, &poses), 1);
        ExpectConsistent(poses[0], p, n, 1e-5);
        if (test::PoseDistance(poses[0], p.cam_from_world) < kExactTolerance) ++found;
      }
      test::PrintRate(std::string("EPnP exact ") + (planar ? "planar " : "general ") + std::to_string(n) +
                          " points", found, kInstances);
      // n = 4 (and 5) general points: P4P has several exact solutions in rare
      // configurations, so only n >= 6 carries the 99.9% requirement.
      EXPECT_GE(found, (n >= 6 || planar ? 0.999 : 0.98) * kInstances) << n << (planar ? " planar" : "");
    }
  }
}

// Nearly coplanar points (thickness 1e-2 .. 3e-5 of the depth, around the
// planar switch at 1e-4): the Procrustes matrix is ill-conditioned (polar
// iteration) or of rank 2 (3 control points; its SVD fallback).
TEST(EPnP, ThinPointCloudsMatchTruth) {
  auto rng = test::TestRng();
  std::uniform_real_distribution<double> uniform(-1, 1);
  std::vector<Rigid3d> poses;
  for (const double thickness : {1e-2, 1e-3, 1e-4, 3e-5}) {
    constexpr int kInstances = 1000;
    int found = 0;
    for (int i = 0; i < kInstances; ++i) {
      auto p = test::RandomAbsolutePose(rng, 10, 0, true);
      // Moving each point along its ray keeps the observations exact.
      for (auto& X : p.points3D_in_world) {
        X = p.cam_from_world.Inverse() * ((1 + thickness * uniform(rng)) * (p.cam_from_world * X));
      }
      ASSERT_EQ(EPnP(p.rays_in_cam, p.points3D_in_world, &poses), 1);
      ExpectConsistent(poses[0], p, 10, 1e-5);
      if (test::PoseDistance(poses[0], p.cam_from_world) < kExactTolerance) ++found;
    }
    test::PrintRate("EPnP exact thin (" + std::to_string(thickness) + ") 10 points", found, kInstances);
    EXPECT_GE(found, 0.999 * kInstances) << thickness;
  }
}

TEST(EPnP, AgreesWithOpenCVAndDegradesWithNoise) {
  auto rng = test::TestRng();
  std::vector<Rigid3d> poses;
  int agreed = 0;
  constexpr int kCompared = 300;
  for (int i = 0; i < kCompared; ++i) {
    const auto p = test::RandomAbsolutePose(rng, 10);
    cv::Mat rvec, tvec;
    cv::solvePnP(test::ToCv(p.points3D_in_world), test::ToCv(p.x), cv::Mat::eye(3, 3, CV_64F), cv::Mat(),
                 rvec, tvec, false, cv::SOLVEPNP_EPNP);
    cv::Mat R_cv;
    cv::Rodrigues(rvec, R_cv);
    const Rigid3d pose_cv(Eigen::Matrix3d(test::FromCv<3, 3>(R_cv)), test::FromCv<3, 1>(tvec));
    ASSERT_EQ(EPnP(p.rays_in_cam, p.points3D_in_world, &poses), 1);
    if (test::PoseDistance(poses[0], pose_cv) < 1e-6) ++agreed;
  }
  std::printf("[info] OpenCV solvePnP(EPNP, 10 points) agreement %d / %d\n", agreed, kCompared);
  EXPECT_GE(agreed, 0.99 * kCompared);
  const double levels[2] = {0.5, 1.0};
  double med_epnp[2], med_dlt[2];
  for (int l = 0; l < 2; ++l) {
    std::vector<double> e_epnp, e_dlt, t_epnp;
    for (int i = 0; i < 2000; ++i) {
      const auto p = test::RandomAbsolutePose(rng, 10, levels[l]);
      if (EPnP(p.rays_in_cam, p.points3D_in_world, &poses) == 1) {
        e_epnp.push_back(RotationErrorDeg(poses[0].rotation, p.cam_from_world.rotation));
        t_epnp.push_back((poses[0].OriginOfBInA() - p.cam_from_world.OriginOfBInA()).norm());
      }
      if (DltPnP(p.rays_in_cam, p.points3D_in_world, &poses) == 1) {
        e_dlt.push_back(RotationErrorDeg(poses[0].rotation, p.cam_from_world.rotation));
      }
    }
    med_epnp[l] = test::Median(e_epnp);
    med_dlt[l] = test::Median(e_dlt);
    std::printf("[noise] %.1f px, 10 points: EPnP median rotation %.4f deg, centre %.4f; DltPnP median rotation %.4f deg\n",
                levels[l], med_epnp[l], test::Median(t_epnp), med_dlt[l]);
  }
  EXPECT_GT(med_epnp[1] / med_epnp[0], 1.4);
  EXPECT_LT(med_epnp[1] / med_epnp[0], 3.0);
  EXPECT_GT(med_dlt[1] / med_dlt[0], 1.4);
  EXPECT_LT(med_dlt[1] / med_dlt[0], 3.0);
  EXPECT_LT(med_epnp[1], 0.5);
}

TEST(DltPnP, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 3000;
  int found = 0;
  std::vector<Rigid3d> poses;
  for (int i = 0; i < kInstances; ++i) {
    const int n = 6 + i % 20;
    const auto p = test::RandomAbsolutePose(rng, n);
    ASSERT_EQ(DltPnP(p.rays_in_cam, p.points3D_in_world, &poses), 1);
    ExpectConsistent(poses[0], p, n, 1e-5);
    if (test::PoseDistance(poses[0], p.cam_from_world) < kExactTolerance) ++found;
  }
  test::PrintRate("DltPnP exact (6..25 points)", found, kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
}

TEST(PnP, DegenerateInputGivesNoSolution) {
  auto rng = test::TestRng();
  std::vector<Rigid3d> poses;
  const auto p = test::RandomAbsolutePose(rng, 8);
  EXPECT_EQ(EPnP({p.rays_in_cam.begin(), p.rays_in_cam.begin() + 3},
                 {p.points3D_in_world.begin(), p.points3D_in_world.begin() + 3}, &poses), 0);
  EXPECT_EQ(DltPnP({p.rays_in_cam.begin(), p.rays_in_cam.begin() + 5},
                   {p.points3D_in_world.begin(), p.points3D_in_world.begin() + 5}, &poses), 0);
  std::vector<Eigen::Vector3d> repeated(8, p.points3D_in_world[0]);
  EXPECT_EQ(EPnP(p.rays_in_cam, repeated, &poses), 0);
  EXPECT_EQ(DltPnP(p.rays_in_cam, repeated, &poses), 0);
  std::vector<Eigen::Vector3d> collinear;
  for (int i = 0; i < 8; ++i) collinear.push_back(Eigen::Vector3d(i, 2 * i, 5 + i));
  EXPECT_EQ(EPnP(p.rays_in_cam, collinear, &poses), 0);
  EXPECT_EQ(DltPnP(p.rays_in_cam, collinear, &poses), 0);
  // Coplanar points: DLT's 12-unknown system is rank deficient; EPnP
  // switches to 3 control points and solves it.
  const auto planar = test::RandomAbsolutePose(rng, 10, 0, true);
  EXPECT_EQ(DltPnP(planar.rays_in_cam, planar.points3D_in_world, &poses), 0);
  EXPECT_EQ(EPnP(planar.rays_in_cam, planar.points3D_in_world, &poses), 1);
  auto nan = p.rays_in_cam;
  nan[4].z() = std::nan("");
  EXPECT_EQ(EPnP(nan, p.points3D_in_world, &poses), 0);
  EXPECT_EQ(DltPnP(nan, p.points3D_in_world, &poses), 0);
  // Points at infinity (huge coordinates along the rays): any returned
  // pose must be finite.
  auto far = p;
  for (size_t i = 0; i < far.points3D_in_world.size(); ++i) {
    far.points3D_in_world[i] = far.cam_from_world.Inverse() * (1e12 * far.rays_in_cam[i]);
  }
  for (int solutions = EPnP(far.rays_in_cam, far.points3D_in_world, &poses); solutions > 0; solutions = 0) {
    EXPECT_TRUE(poses[0].AllFinite());
  }
  for (int solutions = DltPnP(far.rays_in_cam, far.points3D_in_world, &poses); solutions > 0; solutions = 0) {
    EXPECT_TRUE(poses[0].AllFinite());
  }
}

}  // namespace
}  // namespace mvg
