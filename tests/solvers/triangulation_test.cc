// Triangulation: DLT (2 and N views), midpoint, optimal (Lindstrom), angle
// and cheirality; cross-checked with cv::triangulatePoints.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "lib/solvers/triangulation.h"
#include "tests/solvers/opencv_util.h"
#include "tests/solvers/synthetic.h"

namespace mvg {
namespace {

using test::kExactTolerance;

struct MultiView {
  std::vector<Eigen::Matrix3x4d> cams_from_world;
  std::vector<Eigen::Vector2d> points;
  Eigen::Vector3d point3D_in_world;
};

// Seeded (Eigen's Random() uses the global rand() state, which depends on
// the tests that ran before).
Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  return test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1}).normalized();
}

// A point at depth 1..10 in the first camera, seen by num_views cameras
// around it (random rotations, centres within 1 unit of the first).
MultiView RandomMultiView(std::mt19937_64& rng, int num_views, double noise_px = 0) {
  MultiView mv;
  const Rigid3d cam1_from_world = test::RandomRigid3d(rng, 3.0);
  const Eigen::Vector3d X_cam1 = test::RandomPointInFrustum(rng);
  mv.point3D_in_world = cam1_from_world.Inverse() * X_cam1;
  while (static_cast<int>(mv.cams_from_world.size()) < num_views) {
    Rigid3d cam_from_world = cam1_from_world;
    if (!mv.cams_from_world.empty()) {
      // Drawn in gcc's order (tests/test_util.h): the translation, then the
      // rotation's axis, then its angle.
      const Eigen::Vector3d translation_direction = RandomUnit(rng);
      const Eigen::Vector3d translation = translation_direction * test::Uniform(rng, 0.2, 1.0);
      const Eigen::Vector3d axis = RandomUnit(rng);
      const Rigid3d cam_from_cam1(Eigen::Quaterniond(Eigen::AngleAxisd(DegToRad(test::Uniform(rng, 0, 20)), axis)),
                                  translation);
      cam_from_world = cam_from_cam1 * cam1_from_world;
    }
    const Eigen::Vector3d X = cam_from_world * mv.point3D_in_world;
    if (X.z() < 0.5) continue;
    mv.cams_from_world.push_back(cam_from_world.ToMatrix());
    mv.points.push_back(test::Observe(rng, X, noise_px));
  }
  return mv;
}

double RelativeError(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return (a - b).norm() / std::max(1.0, b.norm());
}

TEST(Triangulation, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 5000;
  int found_dlt2 = 0, found_dltn = 0, found_mid = 0, found_opt = 0;
  Eigen::Vector3d X;
  for (int i = 0; i < kInstances; ++i) {
    const auto two = RandomMultiView(rng, 2);
    if (TriangulateDlt(two.cams_from_world, two.points, &X) && RelativeError(X, two.point3D_in_world) < kExactTolerance) ++found_dlt2;
    if (TriangulateMidpoint(two.cams_from_world, two.points, &X) && RelativeError(X, two.point3D_in_world) < kExactTolerance) ++found_mid;
    if (TriangulateOptimal(two.cams_from_world[0], two.cams_from_world[1], two.points[0], two.points[1], &X) &&
        RelativeError(X, two.point3D_in_world) < kExactTolerance) {
      ++found_opt;
    }
    EXPECT_TRUE(HasPositiveDepth(two.cams_from_world, two.point3D_in_world));
    const auto many = RandomMultiView(rng, 2 + i % 8);
    if (TriangulateDlt(many.cams_from_world, many.points, &X) && RelativeError(X, many.point3D_in_world) < kExactTolerance) ++found_dltn;
  }
  test::PrintRate("TriangulateDlt exact (2 views)", found_dlt2, kInstances);
  test::PrintRate("TriangulateDlt exact (2..9 views)", found_dltn, kInstances);
  test::PrintRate("TriangulateMidpoint exact (2 views)", found_mid, kInstances);
  test::PrintRate("TriangulateOptimal exact", found_opt, kInstances);
  EXPECT_GE(found_dlt2, 0.999 * kInstances);
  EXPECT_GE(found_dltn, 0.999 * kInstances);
  EXPECT_GE(found_mid, 0.999 * kInstances);
  EXPECT_GE(found_opt, 0.999 * kInstances);
}

TEST(Triangulation, NoiseErrorGrowsSmoothlyAndMatchesOpenCV) {
  auto rng = test::TestRng();
  Eigen::Vector3d X;
  const double levels[2] = {0.5, 1.0};
  double med[3][2];
  for (int l = 0; l < 2; ++l) {
    std::vector<double> e_dlt, e_mid, e_opt;
    for (int i = 0; i < 3000; ++i) {
      const auto mv = RandomMultiView(rng, 2, levels[l]);
      if (TriangulateDlt(mv.cams_from_world, mv.points, &X)) e_dlt.push_back(RelativeError(X, mv.point3D_in_world));
      if (TriangulateMidpoint(mv.cams_from_world, mv.points, &X)) e_mid.push_back(RelativeError(X, mv.point3D_in_world));
      if (TriangulateOptimal(mv.cams_from_world[0], mv.cams_from_world[1], mv.points[0], mv.points[1], &X)) {
        e_opt.push_back(RelativeError(X, mv.point3D_in_world));
      }
    }
    med[0][l] = test::Median(e_dlt);
    med[1][l] = test::Median(e_mid);
    med[2][l] = test::Median(e_opt);
    std::printf("[noise] %.1f px: median relative 3D error DLT %.5f, midpoint %.5f, optimal %.5f\n", levels[l],
                med[0][l], med[1][l], med[2][l]);
  }
  for (int m = 0; m < 3; ++m) {
    EXPECT_GT(med[m][1] / med[m][0], 1.4);
    EXPECT_LT(med[m][1] / med[m][0], 3.0);
    EXPECT_LT(med[m][1], 0.1);
  }
  // OpenCV's triangulatePoints (homogeneous DLT with unweighted rows): the
  // same point on exact data; under 0.5 px noise the two differ (our rows
  // are normalized to unit length, OpenCV's are not, which here weights them
  // slightly better: OpenCV's median error is ~5% lower), asserted within 10%.
  int agreed = 0;
  std::vector<double> e_ours, e_opencv;
  for (int i = 0; i < 1000; ++i) {
    const bool exact = i % 2;
    const auto mv = RandomMultiView(rng, 2, exact ? 0.0 : 0.5);
    cv::Mat X_cv;
    cv::triangulatePoints(test::ToCvMat(mv.cams_from_world[0]), test::ToCvMat(mv.cams_from_world[1]),
                          std::vector<cv::Point2d>{{mv.points[0].x(), mv.points[0].y()}},
                          std::vector<cv::Point2d>{{mv.points[1].x(), mv.points[1].y()}}, X_cv);
    const Eigen::Vector3d X_opencv = test::FromCv<4, 1>(X_cv).hnormalized();
    ASSERT_TRUE(TriangulateDlt(mv.cams_from_world, mv.points, &X));
    if (exact) {
      if (RelativeError(X, X_opencv) < 1e-7) ++agreed;
    } else {
      e_ours.push_back(RelativeError(X, mv.point3D_in_world));
      e_opencv.push_back(RelativeError(X_opencv, mv.point3D_in_world));
    }
  }
  std::printf("[info] OpenCV triangulatePoints agreement on exact data %d / 500; 0.5 px median error ours %.5f, "
              "OpenCV %.5f\n", agreed, test::Median(e_ours), test::Median(e_opencv));
  EXPECT_GE(agreed, 499);
  EXPECT_LE(test::Median(e_ours), 1.10 * test::Median(e_opencv));
}

TEST(Triangulation, OptimalCorrectionSatisfiesEpipolarConstraint) {
  auto rng = test::TestRng();
  Eigen::Vector3d X;
  for (int i = 0; i < 1000; ++i) {
    const auto mv = RandomMultiView(rng, 2, 1.0);
    ASSERT_TRUE(TriangulateOptimal(mv.cams_from_world[0], mv.cams_from_world[1], mv.points[0], mv.points[1], &X));
    // Reprojections of the result are the corrected points: the sum of
    // squared image distances must not exceed the DLT point's.
    auto cost = [&](const Eigen::Vector3d& P) {
      double c = 0;
      for (int k = 0; k < 2; ++k) c += ((mv.cams_from_world[k] * P.homogeneous()).hnormalized() - mv.points[k]).squaredNorm();
      return c;
    };
    Eigen::Vector3d X_dlt;
    ASSERT_TRUE(TriangulateDlt(mv.cams_from_world, mv.points, &X_dlt));
    EXPECT_LE(cost(X), cost(X_dlt) * (1 + 1e-6) + 1e-18);
  }
}

TEST(Triangulation, AngleAndCheirality) {
  EXPECT_NEAR(TriangulationAngleDeg({-1, 0, 0}, {1, 0, 0}, {0, 0, 1}), 90.0, 1e-12);
  EXPECT_NEAR(TriangulationAngleDeg({0, 0, 0}, {0, 0, 0}, {0, 0, 1}), 0.0, 1e-12);
  EXPECT_NEAR(TriangulationAngleDeg({0, 0, 0}, {1, 0, 0}, {2, 0, 0}), 0.0, 1e-12);
  const std::vector<Eigen::Matrix3x4d> cams = {Rigid3d().ToMatrix(),
                                               Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-1, 0, 0)).ToMatrix()};
  EXPECT_TRUE(HasPositiveDepth(cams, {0.5, 0, 2}));
  EXPECT_FALSE(HasPositiveDepth(cams, {0.5, 0, -2}));
  EXPECT_FALSE(HasPositiveDepth(cams, {0.5, 0, 2}, 3.0));
  EXPECT_FALSE(HasPositiveDepth(cams, {std::nan(""), 0, 2}));
}

TEST(Triangulation, DegenerateInputIsRejected) {
  Eigen::Vector3d X(7, 7, 7);
  const Eigen::Vector3d untouched = X;
  const std::vector<Eigen::Matrix3x4d> cams = {Rigid3d().ToMatrix(),
                                               Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-1, 0, 0)).ToMatrix()};
  // One view.
  EXPECT_FALSE(TriangulateDlt({cams[0]}, {Eigen::Vector2d(0, 0)}, &X));
  EXPECT_FALSE(TriangulateMidpoint({cams[0]}, {Eigen::Vector2d(0, 0)}, &X));
  // Parallel rays (point at infinity).
  const std::vector<Eigen::Vector2d> parallel = {{0.1, 0.2}, {0.1, 0.2}};
  EXPECT_FALSE(TriangulateDlt(cams, parallel, &X));
  EXPECT_FALSE(TriangulateMidpoint(cams, parallel, &X));
  EXPECT_FALSE(TriangulateOptimal(cams[0], cams[1], parallel[0], parallel[1], &X));
  // Coincident centres (pure rotation).
  const std::vector<Eigen::Matrix3x4d> same_center = {
      Rigid3d().ToMatrix(), Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY())),
                                    Eigen::Vector3d::Zero()).ToMatrix()};
  const std::vector<Eigen::Vector2d> rotated = {{0.0, 0.0}, {std::tan(0.2), 0.0}};
  EXPECT_FALSE(TriangulateDlt(same_center, rotated, &X));
  EXPECT_FALSE(TriangulateMidpoint(same_center, rotated, &X));
  EXPECT_FALSE(TriangulateOptimal(same_center[0], same_center[1], rotated[0], rotated[1], &X));
  // NaN.
  const std::vector<Eigen::Vector2d> nan = {{std::nan(""), 0.0}, {0.0, 0.0}};
  EXPECT_FALSE(TriangulateDlt(cams, nan, &X));
  EXPECT_FALSE(TriangulateMidpoint(cams, nan, &X));
  EXPECT_FALSE(TriangulateOptimal(cams[0], cams[1], nan[0], nan[1], &X));
  EXPECT_EQ(X, untouched);
}

}  // namespace
}  // namespace mvg
