#include "lib/geometry/rigid3d.h"

#include <gtest/gtest.h>

#include "lib/geometry/rotation.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

using test::kTolerance;

void ExpectRigidNear(const Rigid3d& a, const Rigid3d& b, double tolerance) {
  EXPECT_LT(RotationErrorDeg(a.rotation, b.rotation), RadToDeg(tolerance));
  EXPECT_LT((a.translation - b.translation).norm(), tolerance);
}

TEST(Rigid3d, GroupAxioms) {
  auto rng = test::TestRng();
  for (int i = 0; i < 1000; ++i) {
    const Rigid3d a = test::RandomRigid3d(rng, 10), b = test::RandomRigid3d(rng, 10),
                  c = test::RandomRigid3d(rng, 10);
    // Identity, inverse, associativity.
    ExpectRigidNear(a * Rigid3d(), a, 1e-12);
    ExpectRigidNear(Rigid3d() * a, a, 1e-12);
    ExpectRigidNear(a * a.Inverse(), Rigid3d(), 1e-12);
    ExpectRigidNear(a.Inverse() * a, Rigid3d(), 1e-12);
    ExpectRigidNear((a * b) * c, a * (b * c), 1e-12);
    ExpectRigidNear((a * b).Inverse(), b.Inverse() * a.Inverse(), 1e-12);
  }
}

TEST(Rigid3d, ActionMatchesMatrixForm) {
  auto rng = test::TestRng();
  for (int i = 0; i < 100; ++i) {
    const Rigid3d cam_from_world = test::RandomRigid3d(rng, 5);
    const Eigen::Vector3d point_in_world = Eigen::Vector3d::Random() * 3;
    const Eigen::Vector3d expected = cam_from_world.ToMatrix() * point_in_world.homogeneous();
    EXPECT_LT((cam_from_world * point_in_world - expected).norm(), kTolerance * 10);
    // Composition acts as successive application.
    const Rigid3d world_from_other = test::RandomRigid3d(rng, 5);
    EXPECT_LT(((cam_from_world * world_from_other) * point_in_world -
               cam_from_world * (world_from_other * point_in_world)).norm(), 1e-12);
    // Round trip through the matrix form.
    ExpectRigidNear(Rigid3d::FromMatrix(cam_from_world.ToMatrix()), cam_from_world, 1e-12);
  }
}

TEST(Rigid3d, CameraCentreMapsToOrigin) {
  auto rng = test::TestRng();
  const Rigid3d cam_from_world = test::RandomRigid3d(rng, 5);
  const Eigen::Vector3d center_in_world = cam_from_world.OriginOfBInA();
  EXPECT_LT((cam_from_world * center_in_world).norm(), 1e-12);
}

TEST(Sim3d, GroupAxiomsAndAction) {
  auto rng = test::TestRng();
  for (int i = 0; i < 300; ++i) {
    // Drawn in gcc's order (tests/test_util.h): translation, rotation, scale.
    const Eigen::Vector3d ta = Eigen::Vector3d::Random();
    const Eigen::Quaterniond ra = test::RandomRotation(rng);
    const Sim3d a(test::Uniform(rng, 0.1, 10), ra, ta);
    const Eigen::Vector3d tb = Eigen::Vector3d::Random();
    const Eigen::Quaterniond rb = test::RandomRotation(rng);
    const Sim3d b(test::Uniform(rng, 0.1, 10), rb, tb);
    const Eigen::Vector3d x = Eigen::Vector3d::Random();
    EXPECT_LT((a.Inverse() * (a * x) - x).norm(), 1e-12);
    EXPECT_LT(((a * b) * x - a * (b * x)).norm(), 1e-11);
    EXPECT_LT((a.ToMatrix() * x.homogeneous() - a * x).norm(), 1e-11);
  }
}

TEST(Sim3d, TransformCamFromWorldKeepsProjections) {
  auto rng = test::TestRng();
  const Sim3d b_from_a(2.5, test::RandomRotation(rng), Eigen::Vector3d(1, -2, 3));
  const Rigid3d cam_from_a = test::RandomRigid3d(rng, 2);
  const Rigid3d cam_from_b = b_from_a.TransformCamFromWorld(cam_from_a);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d x_in_a = Eigen::Vector3d::Random() * 4;
    const Eigen::Vector3d in_cam_a = cam_from_a * x_in_a;
    const Eigen::Vector3d in_cam_b = cam_from_b * (b_from_a * x_in_a);
    // Same ray, depth scaled by the similarity's scale.
    EXPECT_LT((in_cam_b - b_from_a.scale * in_cam_a).norm(), 1e-11);
  }
}

TEST(Sim3d, UmeyamaRecoversTransform) {
  auto rng = test::TestRng();
  const Sim3d b_from_a(0.7, test::RandomRotation(rng), Eigen::Vector3d(0.3, 4, -1));
  Eigen::Matrix3Xd a = Eigen::Matrix3Xd::Random(3, 50), b(3, 50);
  for (int i = 0; i < 50; ++i) b.col(i) = b_from_a * Eigen::Vector3d(a.col(i));
  Sim3d estimate;
  ASSERT_TRUE(EstimateSim3d(a, b, &estimate));
  EXPECT_NEAR(estimate.scale, b_from_a.scale, 1e-12);
  EXPECT_LT(RotationErrorDeg(estimate.rotation, b_from_a.rotation), 1e-9);
  EXPECT_LT((estimate.translation - b_from_a.translation).norm(), 1e-12);
}

TEST(Sim3d, UmeyamaRejectsDegenerate) {
  Sim3d estimate;
  Eigen::Matrix3Xd two = Eigen::Matrix3Xd::Random(3, 2);
  EXPECT_FALSE(EstimateSim3d(two, two, &estimate));
  Eigen::Matrix3Xd collinear(3, 5);
  for (int i = 0; i < 5; ++i) collinear.col(i) = Eigen::Vector3d(1, 2, 3) * i;
  EXPECT_FALSE(EstimateSim3d(collinear, collinear, &estimate));
  Eigen::Matrix3Xd with_nan = Eigen::Matrix3Xd::Random(3, 5);
  with_nan(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(EstimateSim3d(with_nan, with_nan, &estimate));
}

}  // namespace
}  // namespace mvg
