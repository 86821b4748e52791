#include "lib/geometry/rotation.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace mvg {
namespace {

TEST(Rotation, AngleAxisRoundTrip) {
  auto rng = test::TestRng();
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Matrix3d R = test::RandomRotation(rng).toRotationMatrix();
    EXPECT_LT((RotationFromAngleAxis(AngleAxisFromRotation(R)) - R).norm(), 1e-12);
  }
  // Tiny angles stay exact to first order.
  const Eigen::Vector3d tiny(1e-12, -2e-12, 3e-12);
  EXPECT_LT((AngleAxisFromRotation(RotationFromAngleAxis(tiny)) - tiny).norm(), 1e-20);
}

TEST(Rotation, CrossMatrixIsCrossProduct) {
  const Eigen::Vector3d a(1, -2, 3), b(-4, 5, 0.5);
  EXPECT_LT((CrossMatrix(a) * b - a.cross(b)).norm(), 1e-15);
}

TEST(Rotation, ProjectToRotationIsNearestRotation) {
  auto rng = test::TestRng();
  const Eigen::Matrix3d R = test::RandomRotation(rng).toRotationMatrix();
  const Eigen::Matrix3d noisy = R + 1e-3 * Eigen::Matrix3d::Random();
  const Eigen::Matrix3d P = ProjectToRotation(noisy);
  EXPECT_NEAR(P.determinant(), 1.0, 1e-12);
  EXPECT_LT((P * P.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT(RotationErrorDeg(P, R), 0.2);
  // A reflection is turned into a rotation, not kept.
  EXPECT_NEAR(ProjectToRotation(-Eigen::Matrix3d::Identity()).determinant(), 1.0, 1e-12);
}

TEST(Rotation, RotationErrorIsSignInvariantAndPreciseAtSmallAngles) {
  auto rng = test::TestRng();
  const Eigen::Quaterniond q = test::RandomRotation(rng);
  Eigen::Quaterniond minus_q(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_LT(RotationErrorDeg(q, minus_q), 1e-6);
  const double angle_rad = 1e-9;
  const Eigen::Quaterniond q2 = q * Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()));
  // acos would round this to 0 or to ~1e-6 deg; atan2 keeps 6 digits.
  EXPECT_NEAR(RotationErrorDeg(q, q2), RadToDeg(angle_rad), 1e-6 * RadToDeg(angle_rad));
  EXPECT_NEAR(RotationErrorDeg(Eigen::Matrix3d::Identity(),
                               Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix()),
              90.0, 1e-9);
}

TEST(Rotation, AngleBetween) {
  EXPECT_NEAR(AngleBetweenDeg(Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()), 90, 1e-12);
  EXPECT_NEAR(AngleBetweenDeg(Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX()), 180, 1e-12);
  EXPECT_EQ(AngleBetweenDeg(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()), 0);
}

}  // namespace
}  // namespace mvg
