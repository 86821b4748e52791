#include "lib/optim/refine.h"

#include <gtest/gtest.h>

#include "lib/geometry/rotation.h"
#include "lib/optim/cost_functions.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

using test::Uniform;

Eigen::Vector3d RandomPointInFront(std::mt19937_64& rng, const Rigid3d& cam_from_world) {
  const Eigen::Vector3d in_cam = test::UniformVector3(rng, {-2, -1.5, 4}, {2, 1.5, 8});
  return cam_from_world.Inverse() * in_cam;
}

Rigid3d Perturb(std::mt19937_64& rng, const Rigid3d& pose, double angle_rad, double shift) {
  const Eigen::Vector3d aa = test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1});
  const Eigen::Quaterniond dq(RotationFromAngleAxis(aa.normalized() * angle_rad));
  return Rigid3d((dq * pose.rotation).normalized(),
                 pose.translation + shift * Eigen::Vector3d::Random());
}

Eigen::Vector2d Noise(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0, sigma);
  return test::DrawVector2(n, rng);
}

TEST(RefineAbsolutePose, ExactAtTruthAndConvergesFromNoise) {
  auto rng = test::TestRng();
  const Camera camera = Camera::Create(1, CameraModelId::kSimpleRadial, 1000, 800, {900, 500, 400, -0.05});
  const Rigid3d truth = test::RandomRigid3d(rng, 2.0);
  std::vector<Eigen::Vector2d> exact, noisy;
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 100; ++i) {
    points.push_back(RandomPointInFront(rng, truth));
    exact.push_back(*camera.ImgFromCam(truth * points.back()));
    noisy.push_back(exact.back() + Noise(rng, 0.5));
  }
  AbsolutePoseRefineOptions options;
  // At the truth with exact data: zero cost, the pose does not move.
  Rigid3d at_truth = truth;
  Camera cam = camera;
  RefineSummary summary;
  ASSERT_TRUE(RefineAbsolutePose(options, exact, points, &at_truth, &cam, &summary));
  EXPECT_LT(summary.final_cost, 1e-16);
  EXPECT_LT(RotationErrorDeg(at_truth.rotation, truth.rotation), 1e-8);
  // From a 3 degree / 0.2 perturbation with 0.5 px noise.
  Rigid3d estimate = Perturb(rng, truth, DegToRad(3), 0.2);
  ASSERT_TRUE(RefineAbsolutePose(options, noisy, points, &estimate, &cam, &summary));
  EXPECT_LT(RotationErrorDeg(estimate.rotation, truth.rotation), 0.05);
  EXPECT_LT((estimate.translation - truth.translation).norm(), 0.01);
  EXPECT_LT(summary.final_cost, summary.initial_cost);
  // With a wrong focal length, refine it too.
  options.refine_focal_length = true;
  cam.params[0] = 950;
  estimate = Perturb(rng, truth, DegToRad(1), 0.05);
  ASSERT_TRUE(RefineAbsolutePose(options, exact, points, &estimate, &cam));
  EXPECT_NEAR(cam.params[0], 900, 1e-4);
  EXPECT_EQ(cam.params[1], 500);  // Principal point kept.
  EXPECT_LT(RotationErrorDeg(estimate.rotation, truth.rotation), 1e-6);
  // Too few points: untouched, false.
  Rigid3d untouched = truth;
  EXPECT_FALSE(RefineAbsolutePose(options, {exact[0], exact[1]}, {points[0], points[1]}, &untouched, &cam));
}

TEST(RefineAbsolutePose, RobustLossIgnoresOutliers) {
  auto rng = test::TestRng();
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 1000, 800, {900, 910, 500, 400});
  const Rigid3d truth = test::RandomRigid3d(rng, 1.0);
  std::vector<Eigen::Vector2d> observed;
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 200; ++i) {
    points.push_back(RandomPointInFront(rng, truth));
    Eigen::Vector2d xy = *camera.ImgFromCam(truth * points.back()) + Noise(rng, 0.3);
    if (i % 10 == 0) xy += test::UniformVector2(rng, {20, -60}, {60, -20});
    observed.push_back(xy);
  }
  AbsolutePoseRefineOptions options;
  options.loss = LossFunctionType::kCauchy;
  options.loss_scale = 1.0;
  Rigid3d estimate = Perturb(rng, truth, DegToRad(2), 0.1);
  Camera cam = camera;
  ASSERT_TRUE(RefineAbsolutePose(options, observed, points, &estimate, &cam));
  EXPECT_LT(RotationErrorDeg(estimate.rotation, truth.rotation), 0.05);
}

TEST(RefineRelativePose, ConvergesAndKeepsUnitTranslation) {
  auto rng = test::TestRng();
  const Rigid3d cam1_from_world;  // Identity.
  Rigid3d cam2_from_cam1(test::RandomRotation(rng), Eigen::Vector3d(1, 0.2, 0.1));
  cam2_from_cam1.rotation = Eigen::Quaterniond(RotationFromAngleAxis(Eigen::Vector3d(0.1, -0.2, 0.05)));
  cam2_from_cam1.translation.normalize();
  std::vector<Eigen::Vector2d> p1, p2;
  const double sigma = 0.5 / 800;  // 0.5 px at f = 800.
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d X = RandomPointInFront(rng, cam1_from_world);
    const Eigen::Vector3d X2 = cam2_from_cam1 * X;
    if (X2.z() <= 0) continue;
    p1.push_back(X.hnormalized() + Noise(rng, sigma));
    p2.push_back(X2.hnormalized() + Noise(rng, sigma));
  }
  RefineOptions options;
  options.loss_scale = 2.0 / 800;
  Rigid3d estimate = Perturb(rng, cam2_from_cam1, DegToRad(2), 0.1);
  ASSERT_TRUE(RefineRelativePose(options, p1, p2, &estimate));
  EXPECT_NEAR(estimate.translation.norm(), 1, 1e-12);
  EXPECT_LT(RotationErrorDeg(estimate.rotation, cam2_from_cam1.rotation), 0.3);
  EXPECT_LT(AngleBetweenDeg(estimate.translation, cam2_from_cam1.translation), 2.0);
  // The same minimum as when started at the truth.
  Rigid3d from_truth = cam2_from_cam1;
  ASSERT_TRUE(RefineRelativePose(options, p1, p2, &from_truth));
  EXPECT_LT(RotationErrorDeg(estimate.rotation, from_truth.rotation), 1e-4);
  // Noise-free data: the truth exactly.
  std::vector<Eigen::Vector2d> e1, e2;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d X = RandomPointInFront(rng, cam1_from_world);
    e1.push_back(X.hnormalized());
    e2.push_back((cam2_from_cam1 * X).hnormalized());
  }
  estimate = Perturb(rng, cam2_from_cam1, DegToRad(2), 0.1);
  ASSERT_TRUE(RefineRelativePose(options, e1, e2, &estimate));
  EXPECT_LT(RotationErrorDeg(estimate.rotation, cam2_from_cam1.rotation), 1e-6);
  EXPECT_LT(AngleBetweenDeg(estimate.translation, cam2_from_cam1.translation), 1e-5);
  Rigid3d zero_t(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero());
  EXPECT_FALSE(RefineRelativePose(options, p1, p2, &zero_t));
}

TEST(RefineFundamentalMatrix, StaysRankTwoAndReducesSampsonError) {
  auto rng = test::TestRng();
  const Eigen::Matrix3d K = (Eigen::Matrix3d() << 800, 0, 320, 0, 820, 240, 0, 0, 1).finished();
  const Rigid3d cam2_from_cam1(Eigen::Quaterniond(RotationFromAngleAxis(Eigen::Vector3d(0.05, 0.1, 0))),
                               Eigen::Vector3d(1, 0, 0.2));
  const Eigen::Matrix3d E = CrossMatrix(cam2_from_cam1.translation) * cam2_from_cam1.rotation.toRotationMatrix();
  Eigen::Matrix3d F_truth = K.inverse().transpose() * E * K.inverse();
  F_truth /= F_truth.norm();
  std::vector<Eigen::Vector2d> p1, p2;
  for (int i = 0; i < 150; ++i) {
    const Eigen::Vector3d X = RandomPointInFront(rng, Rigid3d());
    p1.push_back((K * X).hnormalized() + Noise(rng, 0.3));
    p2.push_back((K * (cam2_from_cam1 * X)).hnormalized() + Noise(rng, 0.3));
  }
  auto cost = [&](const Eigen::Matrix3d& F) {
    double sum = 0;
    for (size_t i = 0; i < p1.size(); ++i) {
      const double r = SampsonEssentialCost::SampsonResidual<double>(F, p1[i].homogeneous(), p2[i].homogeneous());
      sum += r * r;
    }
    return sum;
  };
  Eigen::Matrix3d F = F_truth + 1e-3 * Eigen::Matrix3d::Random().cwiseProduct(F_truth.cwiseAbs());
  const double before = cost(F);
  RefineOptions options;
  options.loss = LossFunctionType::kTrivial;
  ASSERT_TRUE(RefineFundamentalMatrix(options, p1, p2, &F));
  EXPECT_NEAR(F.norm(), 1, 1e-12);
  EXPECT_LT(std::abs(F.determinant()), 1e-12);
  EXPECT_LT(cost(F), before);
  EXPECT_LE(cost(F), cost(F_truth) * 1.0001);  // At least as good as the truth on noisy data.
  EXPECT_LT(std::sqrt(cost(F) / p1.size()), 0.5);
}

TEST(RefineHomography, RecoversPlaneHomography) {
  auto rng = test::TestRng();
  Eigen::Matrix3d H_truth;
  H_truth << 1.1, 0.05, 10, -0.03, 0.95, -5, 1e-4, -2e-4, 1;
  H_truth /= H_truth.norm();
  std::vector<Eigen::Vector2d> p1, p2, p2_exact;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d x = test::UniformVector2(rng, {0, 0}, {640, 480});
    p1.push_back(x);
    p2_exact.push_back((H_truth * x.homogeneous()).hnormalized());
    p2.push_back(p2_exact.back() + Noise(rng, 0.2));
  }
  Eigen::Matrix3d H = H_truth;
  H(0, 2) += 2e-3;
  H(2, 0) += 1e-6;
  RefineOptions options;
  ASSERT_TRUE(RefineHomography(options, p1, p2, &H));
  if (H(2, 2) * H_truth(2, 2) < 0) H = -H;
  double max_error = 0;
  for (size_t i = 0; i < p1.size(); ++i) {
    max_error = std::max(max_error, ((H * p1[i].homogeneous()).hnormalized() - p2_exact[i]).norm());
  }
  EXPECT_LT(max_error, 0.2);
}

TEST(RefinePoint3D, ConvergesToTruth) {
  auto rng = test::TestRng();
  const Camera camera = Camera::Create(1, CameraModelId::kOpenCV, 1000, 800,
                                       {900, 900, 500, 400, -0.02, 0.01, 0.001, -0.001});
  const Eigen::Vector3d truth(0.3, -0.2, 5);
  std::vector<const Camera*> cameras;
  std::vector<Rigid3d> poses;
  std::vector<Eigen::Vector2d> observed;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector3d center(-1 + 0.5 * i, Uniform(rng, -0.2, 0.2), 0);
    const Rigid3d cam_from_world(Eigen::Quaterniond::Identity(), -center);
    cameras.push_back(&camera);
    poses.push_back(cam_from_world);
    observed.push_back(*camera.ImgFromCam(cam_from_world * truth));
  }
  Eigen::Vector3d X = truth + Eigen::Vector3d(0.05, -0.05, 0.3);
  RefineOptions options;
  options.loss = LossFunctionType::kTrivial;
  ASSERT_TRUE(RefinePoint3D(options, cameras, poses, observed, &X));
  EXPECT_LT((X - truth).norm(), 1e-8);
  Eigen::Vector3d behind(0, 0, -3);
  EXPECT_FALSE(RefinePoint3D(options, cameras, poses, observed, &behind));
  EXPECT_EQ(behind, Eigen::Vector3d(0, 0, -3));
}

TEST(CostFunctions, AutodiffMatchesNumericDifferences) {
  auto rng = test::TestRng();
  const Eigen::Vector2d p1(0.1, -0.2), p2(0.15, -0.1);
  Eigen::Quaterniond q = test::RandomRotation(rng);
  Eigen::Vector3d t = Eigen::Vector3d(0.3, 0.5, -0.8).normalized();
  std::unique_ptr<ceres::CostFunction> autodiff(SampsonEssentialCost::Create(p1, p2));
  ceres::NumericDiffCostFunction<SampsonEssentialCost, ceres::CENTRAL, 1, 4, 3> numeric(
      new SampsonEssentialCost(p1, p2));
  const double* params[] = {q.coeffs().data(), t.data()};
  double r_a, r_n, J_a[2][7], J_n[2][7];
  double* jac_a[] = {J_a[0], J_a[1]};
  double* jac_n[] = {J_n[0], J_n[1]};
  ASSERT_TRUE(autodiff->Evaluate(params, &r_a, jac_a));
  ASSERT_TRUE(numeric.Evaluate(params, &r_n, jac_n));
  EXPECT_NEAR(r_a, r_n, 1e-14);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(J_a[0][k], J_n[0][k], 1e-7);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(J_a[1][k], J_n[1][k], 1e-7);

  // The analytic Sampson cost: same residual and Jacobians as autodiff, at
  // random poses and points.
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Quaterniond qr = test::RandomRotation(rng);
    Eigen::Vector3d tr = Eigen::Vector3d::Random().normalized();
    const Eigen::Vector2d a = Eigen::Vector2d::Random(), b = Eigen::Vector2d::Random();
    std::unique_ptr<ceres::CostFunction> ad(SampsonEssentialCost::Create(a, b));
    SampsonEssentialAnalyticCost analytic(a, b);
    const double* pr[] = {qr.coeffs().data(), tr.data()};
    double ra, rb, JA[2][7], JB[2][7];
    double* ja2[] = {JA[0], JA[1]};
    double* jb2[] = {JB[0], JB[1]};
    ASSERT_TRUE(ad->Evaluate(pr, &ra, ja2));
    ASSERT_TRUE(analytic.Evaluate(pr, &rb, jb2));
    EXPECT_NEAR(ra, rb, 1e-12);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(JA[0][k], JB[0][k], 1e-10) << trial;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(JA[1][k], JB[1][k], 1e-10) << trial;
  }

  // Reprojection through a distorted model.
  Eigen::Vector3d X(0.2, 0.1, 4);
  std::vector<double> params_cam = {800, 810, 320, 240, -0.1, 0.02, 0.001, 0.002};
  std::unique_ptr<ceres::CostFunction> reproj(CreateReprojectionErrorCost(CameraModelId::kOpenCV, {300, 250}));
  ceres::NumericDiffCostFunction<ReprojectionErrorCost<OpenCVModel>, ceres::CENTRAL, 2, 4, 3, 3, 8> reproj_numeric(
      new ReprojectionErrorCost<OpenCVModel>({300, 250}));
  Eigen::Quaterniond q2(RotationFromAngleAxis(Eigen::Vector3d(0.05, -0.02, 0.01)));
  Eigen::Vector3d t2(0.1, 0.2, 0.3);
  const double* p[] = {q2.coeffs().data(), t2.data(), X.data(), params_cam.data()};
  double ra[2], rn[2], A0[8], A1[6], A2[6], A3[16], N0[8], N1[6], N2[6], N3[16];
  double* ja[] = {A0, A1, A2, A3};
  double* jn[] = {N0, N1, N2, N3};
  ASSERT_TRUE(reproj->Evaluate(p, ra, ja));
  ASSERT_TRUE(reproj_numeric.Evaluate(p, rn, jn));
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(A2[k], N2[k], 1e-4 * (1 + std::abs(N2[k])));
  for (int k = 0; k < 16; ++k) EXPECT_NEAR(A3[k], N3[k], 1e-4 * (1 + std::abs(N3[k])));
  for (int k = 0; k < 8; ++k) EXPECT_NEAR(A0[k], N0[k], 1e-4 * (1 + std::abs(N0[k])));
  // The pose-only and point-only variants agree with the full cost's blocks.
  const Camera cam = Camera::Create(1, CameraModelId::kOpenCV, 640, 480, params_cam);
  std::unique_ptr<ceres::CostFunction> pose_only(CreatePoseReprojectionErrorCost(cam, {300, 250}, X));
  std::unique_ptr<ceres::CostFunction> point_only(CreatePointReprojectionErrorCost(cam, {300, 250}, Rigid3d(q2, t2)));
  double rp[2], P0[8], P1[6], rq[2], Q0[6];
  const double* pp[] = {q2.coeffs().data(), t2.data()};
  double* jp[] = {P0, P1};
  const double* pq[] = {X.data()};
  double* jq[] = {Q0};
  ASSERT_TRUE(pose_only->Evaluate(pp, rp, jp));
  ASSERT_TRUE(point_only->Evaluate(pq, rq, jq));
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(rp[k], ra[k], 1e-9);
    EXPECT_NEAR(rq[k], ra[k], 1e-9);
  }
  for (int k = 0; k < 8; ++k) EXPECT_NEAR(P0[k], A0[k], 1e-9 * (1 + std::abs(A0[k])));
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(P1[k], A1[k], 1e-9 * (1 + std::abs(A1[k])));
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(Q0[k], A2[k], 1e-9 * (1 + std::abs(A2[k])));
}

// The analytic pose-only cost against autodiff of the same residual, for
// every camera model (distortion included).
TEST(CostFunctions, PoseReprojectionAnalyticMatchesAutodiff) {
  const std::vector<std::pair<CameraModelId, std::vector<double>>> cameras = {
      {CameraModelId::kSimplePinhole, {500, 320, 240}},
      {CameraModelId::kPinhole, {500, 510, 320, 240}},
      {CameraModelId::kSimpleRadial, {500, 320, 240, -0.1}},
      {CameraModelId::kRadial, {500, 320, 240, -0.1, 0.02}},
      {CameraModelId::kOpenCV, {500, 510, 320, 240, -0.1, 0.02, 0.001, -0.002}},
      {CameraModelId::kFullOpenCV, {500, 510, 320, 240, -0.1, 0.02, 0.001, -0.002, 0.01, 0.001, -0.001, 0.0005}},
      {CameraModelId::kOpenCVFisheye, {300, 310, 320, 240, 0.05, -0.01, 0.002, -0.0005}},
  };
  const Eigen::Vector3d X(0.3, -0.2, 4.0);
  Eigen::Quaterniond q(RotationFromAngleAxis(Eigen::Vector3d(0.05, -0.02, 0.01)));
  Eigen::Vector3d t(0.1, 0.2, 0.3);
  for (const auto& [model_id, params] : cameras) {
    const Camera camera = Camera::Create(1, model_id, 640, 480, params);
    std::unique_ptr<ceres::CostFunction> analytic(CreatePoseReprojectionErrorCost(camera, {300, 250}, X));
    ceres::CostFunction* autodiff = nullptr;
    ASSERT_TRUE(VisitCameraModel(model_id, [&](auto model) {
      autodiff = PoseReprojectionErrorCost<decltype(model)>::Create({300, 250}, X, camera.params.data());
    }));
    std::unique_ptr<ceres::CostFunction> owned(autodiff);
    const double* p[] = {q.coeffs().data(), t.data()};
    double ra[2], rb[2], A0[8], A1[6], B0[8], B1[6];
    double* ja[] = {A0, A1};
    double* jb[] = {B0, B1};
    ASSERT_TRUE(analytic->Evaluate(p, ra, ja));
    ASSERT_TRUE(owned->Evaluate(p, rb, jb));
    for (int k = 0; k < 2; ++k) EXPECT_NEAR(ra[k], rb[k], 1e-10) << CameraModelName(model_id);
    for (int k = 0; k < 8; ++k) EXPECT_NEAR(A0[k], B0[k], 1e-9 * (1 + std::abs(B0[k]))) << CameraModelName(model_id);
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(A1[k], B1[k], 1e-9 * (1 + std::abs(B1[k]))) << CameraModelName(model_id);
    double rc[2];
    ASSERT_TRUE(analytic->Evaluate(p, rc, nullptr));
    EXPECT_EQ(rc[0], ra[0]);
    EXPECT_EQ(rc[1], ra[1]);
  }
}

}  // namespace
}  // namespace mvg
