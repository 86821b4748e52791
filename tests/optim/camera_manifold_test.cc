// CameraParamsManifold (lib/optim/camera_manifold.h): which parameters each
// refinement moves, and the manifold's laws (Minus inverts Plus on the
// tangent space, the Jacobians are those of Plus and of its least-squares
// inverse) with and without fy tied to fx.
#include "lib/optim/camera_manifold.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <stdexcept>
#include <vector>

namespace mvg {
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Camera OpenCVCamera() {
  Camera camera = Camera::CreateDefault(1, CameraModelId::kOpenCV, 600, 640, 480);
  camera.params = {600, 612, 321, 239, -0.1, 0.02, 0.001, -0.002};
  return camera;
}

TEST(CameraTangentOf, FreeIndicesAndTheTie) {
  const Camera camera = OpenCVCamera();
  EXPECT_EQ(CameraTangentOf(camera, {true, false, true, true}).free, (std::vector<int>{0, 1, 4, 5, 6, 7}));
  EXPECT_EQ(CameraTangentOf(camera, {true, false, true, true}).fy_per_fx, 0);
  const CameraTangent tied = CameraTangentOf(camera, {true, true, false, false});
  EXPECT_EQ(tied.free, (std::vector<int>{0, 2, 3}));
  EXPECT_DOUBLE_EQ(tied.fy_per_fx, 612.0 / 600.0);
  // No tie without a free focal length, nor on a one-focal model.
  EXPECT_EQ(CameraTangentOf(camera, {false, false, true, false}).fy_per_fx, 0);
  const Camera simple = Camera::CreateDefault(1, CameraModelId::kSimpleRadial, 600, 640, 480);
  EXPECT_EQ(CameraTangentOf(simple, {true, false, true, false}).free, (std::vector<int>{0, 3}));
  EXPECT_EQ(CameraTangentOf(simple, {true, false, true, false}).fy_per_fx, 0);
}

TEST(CameraParamsManifold, LawsWithAndWithoutTheTie) {
  const Camera camera = OpenCVCamera();
  std::mt19937 rng(4);
  std::normal_distribution<double> normal;
  for (const bool aspect_ratio : {true, false}) {
    SCOPED_TRACE(aspect_ratio);
    const CameraTangent tangent = CameraTangentOf(camera, {true, false, true, aspect_ratio});
    const CameraParamsManifold manifold(8, tangent);
    const int m = manifold.TangentSize();
    EXPECT_EQ(manifold.AmbientSize(), 8);
    EXPECT_EQ(m, aspect_ratio ? 6 : 5);
    const double* x = camera.params.data();
    Eigen::VectorXd delta(m);
    for (int t = 0; t < m; ++t) delta[t] = normal(rng);
    Eigen::VectorXd y(8), back(m);
    ASSERT_TRUE(manifold.Plus(x, delta.data(), y.data()));
    ASSERT_TRUE(manifold.Minus(y.data(), x, back.data()));
    EXPECT_LT((back - delta).norm(), 1e-12);
    // The held parameters are held; the tie keeps fy / fx.
    EXPECT_EQ(y[2], x[2]);
    EXPECT_EQ(y[3], x[3]);
    if (!aspect_ratio) EXPECT_NEAR(y[1] / y[0], x[1] / x[0], 1e-15);
    RowMajor plus(8, m), minus(m, 8);
    ASSERT_TRUE(manifold.PlusJacobian(x, plus.data()));
    ASSERT_TRUE(manifold.MinusJacobian(x, minus.data()));
    // Plus is affine in delta, so its Jacobian gives the step exactly.
    EXPECT_LT((plus * delta - (y - Eigen::Map<const Eigen::VectorXd>(x, 8))).norm(), 1e-12);
    EXPECT_LT((minus * plus - Eigen::MatrixXd::Identity(m, m)).norm(), 1e-15);
    // Minus of a point off the tangent space: the least-squares step, whose
    // residual is orthogonal to the tangent space.
    Eigen::VectorXd z = y;
    z[1] += 0.7;
    z[2] += 0.3;
    ASSERT_TRUE(manifold.Minus(z.data(), x, back.data()));
    const Eigen::VectorXd residual = (z - Eigen::Map<const Eigen::VectorXd>(x, 8)) - plus * back;
    EXPECT_LT((plus.transpose() * residual).norm(), 1e-12);
  }
}

TEST(CameraParamsManifold, RejectsAnInconsistentTangent) {
  EXPECT_THROW(CameraParamsManifold(8, CameraTangent{{0, 1, 4}, 1.0}), std::invalid_argument);  // fy free and tied.
  EXPECT_THROW(CameraParamsManifold(8, CameraTangent{{2, 3}, 1.0}), std::invalid_argument);     // fx held.
  EXPECT_THROW(CameraParamsManifold(8, CameraTangent{{0, 9}, 0.0}), std::invalid_argument);     // Out of range.
  EXPECT_THROW(CameraParamsManifold(8, CameraTangent{{4, 0}, 0.0}), std::invalid_argument);     // Not ascending.
  EXPECT_THROW(CameraParamsManifold(8, CameraTangent{{0}, -1.0}), std::invalid_argument);       // Negative ratio.
}

}  // namespace
}  // namespace mvg
