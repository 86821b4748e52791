#include "lib/optim/bundle_adjustment.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <memory>

#include "bench/bundle_problem.h"
#include "lib/geometry/rotation.h"
#include "lib/io/bal.h"
#include "lib/optim/cost_functions.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

using test::Uniform;

constexpr double kMaxRotationErrorDeg = 0.01;  // The acceptance bar.

// The acceptance perturbation: poses by 1 degree and 2% of the extent, points
// by 1%, focal lengths by 1%, distortion zeroed; the observations carry 0.5 px
// of noise from the generator.
bench::BundleProblem PerturbedProblem(const bench::BundleProblemOptions& options, Reconstruction* start) {
  bench::BundleProblem problem = bench::MakeBundleProblem(options);
  *start = problem.truth;
  bench::PerturbBundleProblem(options.seed + 1, problem.extent, 1.0, 0.02, 0.01, 0.01, start);
  return problem;
}

// The orbit of bench/bundle_problem.h: an object-centred capture.
bench::BundleProblemOptions OrbitOptions(int num_images, int num_points) {
  bench::BundleProblemOptions options;
  options.orbit = true;
  options.num_images = num_images;
  options.points_per_image = num_points;
  return options;
}

// The aerial survey of bench/bundle_problem.h, perturbed.
bench::BundleProblem PerturbedProblem(CameraModelId model_id, int num_images, Reconstruction* start) {
  bench::BundleProblemOptions options;
  options.num_images = num_images;
  options.camera_model = model_id;
  options.seed = 7;
  return PerturbedProblem(options, start);
}


double MaxOf(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }

// The one test of which models are perspective (mirrored behind the camera,
// Jacobians chained around the distortion): every model but the fisheye.
TEST(IsPerspectiveModel, EveryModelButTheFisheye) {
  ForEachCameraModel([&](auto model) {
    using Model = decltype(model);
    EXPECT_EQ(IsPerspectiveModel<Model>(), Model::kModelId != CameraModelId::kOpenCVFisheye) << Model::kName;
  });
  static_assert(IsPerspectiveModel<SimpleRadialModel>() && !IsPerspectiveModel<OpenCVFisheyeModel>());
}

// The analytic cost (and its pose- and image-block forms) against autodiff
// of the same residual, for every camera model, points in front and
// (perspective models: mirrored) behind.
TEST(BundleReprojectionAnalyticCost, MatchesAutodiffForEveryModel) {
  auto rng = test::TestRng();
  ForEachCameraModel([&](auto model) {
    using Model = decltype(model);
    SCOPED_TRACE(Model::kName);
    for (int trial = 0; trial < 50; ++trial) {
      const Rigid3d cam_from_world = test::RandomRigid3d(rng, 1.0);
      const bool behind = IsPerspectiveModel<Model>() && trial % 5 == 0;
      const double depth = (behind ? -1 : 1) * Uniform(rng, 2, 5);  // gcc's order (tests/test_util.h)
      const Eigen::Vector2d xy_in_cam = test::UniformVector2(rng, {-1, -1}, {1, 1});
      const Eigen::Vector3d in_cam(xy_in_cam.x(), xy_in_cam.y(), depth);
      Eigen::Vector3d point = cam_from_world.Inverse() * in_cam;
      std::vector<double> params(Model::kNumParams);
      params[0] = Uniform(rng, 400, 900);
      for (int k = 1; k < Model::kFocalCount; ++k) params[k] = params[0] * Uniform(rng, 0.95, 1.05);
      params[Model::kFocalCount] = Uniform(rng, 300, 500);
      params[Model::kFocalCount + 1] = Uniform(rng, 200, 400);
      for (int k = Model::kFocalCount + 2; k < Model::kNumParams; ++k) params[k] = Uniform(rng, -0.02, 0.02);
      const Eigen::Vector2d xy = test::UniformVector2(rng, {0, 0}, {800, 600});
      Eigen::Vector4d q = cam_from_world.rotation.coeffs();
      Eigen::Vector3d t = cam_from_world.translation;
      const double* parameters[4] = {q.data(), t.data(), point.data(), params.data()};
      BundleReprojectionAnalyticCost<Model> analytic(xy);
      std::unique_ptr<ceres::CostFunction> autodiff(ReprojectionErrorCost<Model, true>::Create(xy));
      double ra[2], rb[2];
      std::vector<std::vector<double>> ja(4), jb(4);
      double* pa[4];
      double* pb[4];
      const int sizes[4] = {4, 3, 3, Model::kNumParams};
      for (int b = 0; b < 4; ++b) {
        ja[b].resize(2 * sizes[b]);
        jb[b].resize(2 * sizes[b]);
        pa[b] = ja[b].data();
        pb[b] = jb[b].data();
      }
      ASSERT_TRUE(analytic.Evaluate(parameters, ra, pa));
      ASSERT_TRUE(autodiff->Evaluate(parameters, rb, pb));
      EXPECT_NEAR(ra[0], rb[0], 1e-9);
      EXPECT_NEAR(ra[1], rb[1], 1e-9);
      for (int b = 0; b < 4; ++b) {
        for (size_t k = 0; k < ja[b].size(); ++k) {
          EXPECT_NEAR(ja[b][k], jb[b][k], 1e-7 * (1 + std::abs(jb[b][k]))) << "block " << b << " entry " << k;
        }
      }
      // Residuals only.
      double rc[2];
      ASSERT_TRUE(analytic.Evaluate(parameters, rc, nullptr));
      EXPECT_EQ(rc[0], ra[0]);
      EXPECT_EQ(rc[1], ra[1]);
      // One block per image: [q t params] and the point, the same residual
      // and the same derivatives side by side.
      std::vector<double> block(q.data(), q.data() + 4);
      block.insert(block.end(), t.data(), t.data() + 3);
      block.insert(block.end(), params.begin(), params.end());
      const double* image_parameters[2] = {block.data(), point.data()};
      BundleImageBlockAnalyticCost<Model> image_block(xy);
      constexpr int kBlock = 7 + Model::kNumParams;
      std::vector<double> j_block(2 * kBlock), j_point(6);
      double* pc[2] = {j_block.data(), j_point.data()};
      double rd[2];
      ASSERT_TRUE(image_block.Evaluate(image_parameters, rd, pc));
      EXPECT_EQ(rd[0], ra[0]);
      EXPECT_EQ(rd[1], ra[1]);
      for (int row = 0; row < 2; ++row) {
        for (int k = 0; k < 4; ++k) EXPECT_EQ(j_block[row * kBlock + k], ja[0][row * 4 + k]);
        for (int k = 0; k < 3; ++k) EXPECT_EQ(j_block[row * kBlock + 4 + k], ja[1][row * 3 + k]);
        for (int k = 0; k < Model::kNumParams; ++k) {
          EXPECT_EQ(j_block[row * kBlock + 7 + k], ja[3][row * Model::kNumParams + k]);
        }
        for (int k = 0; k < 3; ++k) EXPECT_EQ(j_point[row * 3 + k], ja[2][row * 3 + k]);
      }
      // One block per pose: [q t], the point and the camera; and with the
      // camera's Jacobian not asked for (a constant camera), the others
      // unchanged.
      const double* pose_parameters[3] = {block.data(), point.data(), params.data()};
      BundlePoseBlockAnalyticCost<Model> pose_block(xy);
      std::vector<double> j_pose(14), j_pose_point(6), j_pose_camera(2 * Model::kNumParams);
      for (const bool camera_jacobian : {true, false}) {
        double* pe[3] = {j_pose.data(), j_pose_point.data(), camera_jacobian ? j_pose_camera.data() : nullptr};
        double re[2];
        ASSERT_TRUE(pose_block.Evaluate(pose_parameters, re, pe));
        EXPECT_EQ(re[0], ra[0]);
        EXPECT_EQ(re[1], ra[1]);
        for (int row = 0; row < 2; ++row) {
          for (int k = 0; k < 4; ++k) EXPECT_EQ(j_pose[row * 7 + k], ja[0][row * 4 + k]);
          for (int k = 0; k < 3; ++k) EXPECT_EQ(j_pose[row * 7 + 4 + k], ja[1][row * 3 + k]);
          for (int k = 0; k < 3; ++k) EXPECT_EQ(j_pose_point[row * 3 + k], ja[2][row * 3 + k]);
          for (int k = 0; camera_jacobian && k < Model::kNumParams; ++k) {
            EXPECT_EQ(j_pose_camera[row * Model::kNumParams + k], ja[3][row * Model::kNumParams + k]);
          }
        }
      }
      double rf[2];
      ASSERT_TRUE(pose_block.Evaluate(pose_parameters, rf, nullptr));
      EXPECT_EQ(rf[0], ra[0]);
      EXPECT_EQ(rf[1], ra[1]);
    }
  });
}

TEST(BundleAdjust, ZeroCostAndNoMotionAtExactTruth) {
  bench::BundleProblemOptions options;
  options.num_images = 9;
  options.noise_px = 0;
  options.camera_model = CameraModelId::kOpenCV;
  const bench::BundleProblem problem = bench::MakeBundleProblem(options);
  Reconstruction reconstruction = problem.truth;
  const BundleAdjustmentReport report = BundleAdjust(BundleAdjustmentOptions(), &reconstruction);
  ASSERT_TRUE(report.success) << report.message;
  EXPECT_LT(report.initial_cost, 1e-12);
  EXPECT_LT(report.final_cost, 1e-12);
  for (auto& [point3D_id, point3D] : reconstruction.points3D) {
    EXPECT_LT(point3D.error, 1e-6);
    point3D.error = problem.truth.points3D.at(point3D_id).error;
  }
  std::vector<std::string> differences;
  EXPECT_TRUE(ReconstructionsEqual(problem.truth, reconstruction, 1e-9, &differences))
      << (differences.empty() ? "" : differences.front());
}

// The acceptance test on generated ground truth: perturbed poses, points and
// focal lengths, zero initial distortion, 0.5 px noise, intrinsics refined.
class BundleConvergence : public testing::TestWithParam<CameraModelId> {};

TEST_P(BundleConvergence, ConvergesToRotationErrorsBelowBar) {
  Reconstruction start;
  // An object-centred capture: 16 images of 2000 x 2000 px around 3000 points
  // (each seen by most images). The rotations' precision is noise-limited
  // (zero noise converges to 1e-10 degree): 0.5 px on 1000 x 1000 px images
  // leaves a 0.015 degree maximum, 0.022 with 1000 points.
  bench::BundleProblemOptions problem_options = OrbitOptions(16, 3000);
  problem_options.image_size = 2000;
  problem_options.camera_model = GetParam();
  const bench::BundleProblem problem = PerturbedProblem(problem_options, &start);
  const double start_error = MaxOf(bench::AlignedRotationErrorsDeg(problem.truth, start));
  BundleAdjustmentOptions options;
  options.refine_cameras = {true, false, true};  // Focal length and distortion, as COLMAP's default.
  Reconstruction estimate = start;
  const BundleAdjustmentReport report = BundleAdjust(options, &estimate);
  ASSERT_TRUE(report.success) << report.message;
  EXPECT_TRUE(report.converged) << report.message;
  const std::vector<double> errors = bench::AlignedRotationErrorsDeg(problem.truth, estimate);
  EXPECT_GT(start_error, 0.5);
  EXPECT_LT(MaxOf(errors), kMaxRotationErrorDeg) << "from " << start_error << " deg";
  // 0.5 px per coordinate: |r| has an RMS of 0.71 px at the truth, a little
  // less at the optimum (the parameters absorb some noise).
  EXPECT_LT(report.final_rms_px, 0.72);
  EXPECT_GT(report.final_rms_px, 0.6);
  const Camera& true_camera = problem.truth.cameras.at(1);
  const Camera& camera = estimate.cameras.at(1);
  EXPECT_NEAR(camera.params[0] / true_camera.params[0], 1.0, 2e-3);
}

INSTANTIATE_TEST_SUITE_P(Models, BundleConvergence,
                         testing::Values(CameraModelId::kPinhole, CameraModelId::kOpenCV,
                                         CameraModelId::kOpenCVFisheye),
                         [](const testing::TestParamInfo<CameraModelId>& info) {
                           std::string name = CameraModelName(info.param);
                           name.erase(std::remove(name.begin(), name.end(), '_'), name.end());
                           return name;
                         });

// Both minimizers (Ceres and schur_lm) hold the same gauge.
TEST(BundleAdjust, GaugeFixedWhenNothingIsFixed) {
  Reconstruction start;
  PerturbedProblem(CameraModelId::kPinhole, 9, &start);
  for (const BundleMinimizer minimizer : {BundleMinimizer::kCeres, BundleMinimizer::kSchurLm}) {
    SCOPED_TRACE(BundleMinimizerName(minimizer));
    BundleAdjustmentOptions options;
    options.minimizer = minimizer;
    Reconstruction estimate = start;
    const BundleAdjustmentReport report = BundleAdjust(options, &estimate);
    ASSERT_TRUE(report.success);
    EXPECT_EQ(report.minimizer, BundleMinimizerName(minimizer));
    const Image& first_before = start.images.begin()->second;
    const Image& first_after = estimate.images.begin()->second;
    EXPECT_EQ(first_before.cam_from_world.translation, first_after.cam_from_world.translation);
    EXPECT_EQ(first_before.cam_from_world.rotation.coeffs(), first_after.cam_from_world.rotation.coeffs());
    // Some second camera keeps its distance to the first (the scale gauge).
    double best = 1e300;
    for (const auto& [image_id, image] : start.images) {
      if (image_id == first_before.image_id) continue;
      const double before = (image.CenterInWorld() - first_before.CenterInWorld()).norm();
      const double after = (estimate.images.at(image_id).CenterInWorld() - first_after.CenterInWorld()).norm();
      best = std::min(best, std::abs(after / before - 1));
    }
    EXPECT_LT(best, 1e-6);
    // The first pose is constant (8 of 9 images free) and the scale is held by
    // a residual, not a parameter: 8 x 6 pose, 3 per point, the PINHOLE's fx, fy.
    EXPECT_EQ(report.num_parameters, 8 * 6 + 3 * estimate.points3D.size() + 2);
  }
}

TEST(BundleAdjust, FixedImagesPointsAndCamerasStayPut) {
  Reconstruction start;
  PerturbedProblem(CameraModelId::kSimpleRadial, 9, &start);
  BundleAdjustmentOptions options;
  options.fixed_image_ids = {3, 7};
  const point3D_t fixed_point = start.points3D.begin()->first;
  options.fixed_point3D_ids = {fixed_point};
  options.refine_cameras = {false, false, false};
  Reconstruction estimate = start;
  const BundleAdjustmentReport report = BundleAdjust(options, &estimate);
  ASSERT_TRUE(report.success);
  EXPECT_LT(report.final_cost, report.initial_cost);
  for (const image_t id : {3u, 7u}) {
    EXPECT_EQ(estimate.images.at(id).cam_from_world.translation, start.images.at(id).cam_from_world.translation);
  }
  EXPECT_NE(estimate.images.at(1).cam_from_world.translation, start.images.at(1).cam_from_world.translation);
  EXPECT_EQ(estimate.points3D.at(fixed_point).xyz, start.points3D.at(fixed_point).xyz);
  EXPECT_EQ(estimate.cameras.at(1).params, start.cameras.at(1).params);
}

TEST(BundleAdjust, LocalAdjustmentMovesOnlyTheLocalImagesAndTheirPoints) {
  Reconstruction start;
  const bench::BundleProblem problem = PerturbedProblem(CameraModelId::kPinhole, 16, &start);
  // Start from the truth except around images 6 and 7.
  start.images = problem.truth.images;
  for (const image_t id : {6u, 7u}) start.images.at(id).cam_from_world.translation += Eigen::Vector3d(0.02, -0.01, 0.01);
  BundleAdjustmentOptions options;
  options.local_image_ids = {6, 7};
  Reconstruction estimate = start;
  const BundleAdjustmentReport report = BundleAdjust(options, &estimate);
  ASSERT_TRUE(report.success) << report.message;
  std::set<point3D_t> local_points;
  for (const image_t id : {6u, 7u}) {
    for (const Point2D& p : start.images.at(id).points2D) local_points.insert(p.point3D_id);
  }
  EXPECT_EQ(report.num_points3D, local_points.size());
  EXPECT_GT(report.num_images, 2u);  // The neighbours, held constant.
  for (const auto& [image_id, image] : start.images) {
    const bool moved = estimate.images.at(image_id).cam_from_world.translation != image.cam_from_world.translation;
    EXPECT_EQ(moved, image_id == 6 || image_id == 7) << "image " << image_id;
  }
  for (const auto& [point3D_id, point3D] : start.points3D) {
    if (local_points.count(point3D_id) == 0) {
      EXPECT_EQ(estimate.points3D.at(point3D_id).xyz, point3D.xyz);
    }
  }
  // Free: the two local poses, their points, and the shared PINHOLE camera's
  // fx, fy (a local image uses it); no gauge residual, the neighbours fix it.
  EXPECT_EQ(report.num_parameters, 2 * 6 + 3 * local_points.size() + 2);
  EXPECT_NE(estimate.cameras.at(1).params, start.cameras.at(1).params);
}

TEST(BundleAdjust, ByteIdenticalForAnyThreadCount) {
  Reconstruction start;
  PerturbedProblem(CameraModelId::kOpenCV, 25, &start);
  BundleAdjustmentOptions options;
  Reconstruction one = start, two = start;
  options.num_threads = 1;
  const BundleAdjustmentReport r1 = BundleAdjust(options, &one);
  options.num_threads = 2;
  const BundleAdjustmentReport r2 = BundleAdjust(options, &two);
  std::vector<std::string> differences;
  EXPECT_TRUE(ReconstructionsEqual(one, two, 0, &differences)) << (differences.empty() ? "" : differences.front());
  EXPECT_EQ(r1.final_cost, r2.final_cost);
  EXPECT_EQ(r1.num_iterations, r2.num_iterations);
}

TEST(BundleAdjust, EveryLinearSolverReachesTheSameOptimum) {
  Reconstruction start;
  PerturbedProblem(CameraModelId::kPinhole, 16, &start);
  std::vector<double> costs;
  for (const BundleLinearSolver solver : {BundleLinearSolver::kDenseSchur, BundleLinearSolver::kSparseSchur,
                                          BundleLinearSolver::kIterativeSchur}) {
    for (const BundlePreconditioner preconditioner :
         {BundlePreconditioner::kSchurJacobi, BundlePreconditioner::kClusterJacobi}) {
      if (solver != BundleLinearSolver::kIterativeSchur && preconditioner != BundlePreconditioner::kSchurJacobi) continue;
      BundleAdjustmentOptions options;
      options.linear_solver = solver;
      options.preconditioner = preconditioner;
      Reconstruction estimate = start;
      const BundleAdjustmentReport report = BundleAdjust(options, &estimate);
      ASSERT_TRUE(report.success) << report.message;
      EXPECT_EQ(report.linear_solver, BundleLinearSolverName(solver));
      costs.push_back(report.final_cost);
    }
  }
  for (const double cost : costs) EXPECT_NEAR(cost, costs.front(), 1e-5 * costs.front());
}

TEST(BundleAdjust, RobustLossResistsOutliers) {
  Reconstruction start;
  const bench::BundleProblem problem = PerturbedProblem(OrbitOptions(12, 1000), &start);
  // 5% of the observations 20-40 px off.
  auto rng = test::TestRng();
  size_t n = 0;
  for (auto& [image_id, image] : start.images) {
    for (Point2D& point2D : image.points2D) {
      if (++n % 20 == 0) point2D.xy += test::UniformVector2(rng, {20, -40}, {40, -20});
    }
  }
  BundleAdjustmentOptions options;
  options.loss = BundleLoss::kCauchy;
  options.loss_scale_px = 1;
  Reconstruction robust = start;
  ASSERT_TRUE(BundleAdjust(options, &robust).success);
  options.loss = BundleLoss::kTrivial;
  Reconstruction plain = start;
  ASSERT_TRUE(BundleAdjust(options, &plain).success);
  const double robust_error = MaxOf(bench::AlignedRotationErrorsDeg(problem.truth, robust));
  const double plain_error = MaxOf(bench::AlignedRotationErrorsDeg(problem.truth, plain));
  EXPECT_LT(robust_error, 0.5 * plain_error) << robust_error << " vs " << plain_error;
  // Filtering at 5 px after the robust solve removes the outliers (about n/20).
  size_t points_removed = 0;
  const size_t removed = FilterObservations(5.0, &robust, &points_removed);
  EXPECT_GE(removed, n / 20 * 8 / 10);
  EXPECT_LE(removed, n / 20 * 3 / 2);
  EXPECT_EQ(robust.Validate(), "");
  for (const auto& [point3D_id, point3D] : robust.points3D) EXPECT_GE(point3D.track.size(), 2u);
}

// Both minimizers: the limit, the callbacks (iteration 0, then each step).
TEST(BundleAdjust, IterationLimitKeepsTheBestIterate) {
  Reconstruction start;
  PerturbedProblem(CameraModelId::kPinhole, 9, &start);
  for (const BundleMinimizer minimizer : {BundleMinimizer::kCeres, BundleMinimizer::kSchurLm}) {
    SCOPED_TRACE(BundleMinimizerName(minimizer));
    BundleAdjustmentOptions options;
    options.minimizer = minimizer;
    options.max_num_iterations = 2;
    std::vector<BundleIteration> seen;
    Reconstruction estimate = start;
    const BundleAdjustmentReport report =
        BundleAdjust(options, &estimate, [&](const BundleIteration& it) { seen.push_back(it); });
    EXPECT_TRUE(report.success);
    EXPECT_FALSE(report.converged);
    EXPECT_EQ(report.termination, "no_convergence");
    EXPECT_EQ(report.num_iterations, 2);
    ASSERT_EQ(seen.size(), 3u);  // Iteration 0 (the start) and two steps.
    EXPECT_EQ(seen[0].iteration, 0);
    EXPECT_LT(seen[2].cost, seen[0].cost);
    EXPECT_LT(report.final_cost, report.initial_cost);
  }
}

TEST(BundleAdjust, InvalidInputLeavesTheModelUntouched) {
  Reconstruction start;
  PerturbedProblem(CameraModelId::kPinhole, 9, &start);
  // A point seen once.
  Reconstruction bad = start;
  Point3D& point3D = bad.points3D.begin()->second;
  while (point3D.track.size() > 1) {
    const TrackElement element = point3D.track.back();
    bad.images.at(element.image_id).points2D[element.point2D_idx].point3D_id = kInvalidPoint3DId;
    point3D.track.pop_back();
  }
  const Reconstruction copy = bad;
  const BundleAdjustmentReport report = BundleAdjust(BundleAdjustmentOptions(), &bad);
  EXPECT_FALSE(report.success);
  EXPECT_EQ(report.termination, "invalid_input");
  EXPECT_NE(report.message.find("seen by 1 image"), std::string::npos) << report.message;
  std::vector<std::string> differences;
  EXPECT_TRUE(ReconstructionsEqual(copy, bad, 0, &differences));
  // NaN in a camera.
  Reconstruction nan = start;
  nan.cameras.at(1).params[2] = std::nan("");
  EXPECT_EQ(BundleAdjust(BundleAdjustmentOptions(), &nan).termination, "invalid_input");
  EXPECT_FALSE(ValidateForBundleAdjustment(nan).empty());
  // Options are programmer errors.
  BundleAdjustmentOptions options;
  options.loss_scale_px = -1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

// Real data: BAL's ladybug-49-1800 reaches (within 0.1% of) the optimum an
// independent solver finds, 3001.37, keeping all 10863 observations, the 31
// behind their cameras at the start included.
// One camera per image: the analytic cost then runs on one block per image
// (rotation, translation, camera) with the first pose held by a gauge
// residual; autodiff keeps the separate blocks and a constant first pose.
// Both must reach the same optimum, and the first image must stay put.
TEST(BundleAdjust, ImageBlocksReachTheSameOptimumAsSeparateBlocks) {
  bench::BundleProblemOptions problem_options;
  problem_options.num_images = 12;
  problem_options.shared_camera = false;
  problem_options.camera_model = CameraModelId::kSimpleRadial;
  Reconstruction start;
  PerturbedProblem(problem_options, &start);
  ASSERT_EQ(start.cameras.size(), start.images.size());
  BundleAdjustmentOptions options;
  options.function_tolerance = options.gradient_tolerance = options.parameter_tolerance = 1e-14;
  Reconstruction blocks = start, separate = start;
  const BundleAdjustmentReport with_blocks = BundleAdjust(options, &blocks);
  options.analytic_jacobians = false;
  const BundleAdjustmentReport with_separate = BundleAdjust(options, &separate);
  ASSERT_TRUE(with_blocks.success && with_separate.success);
  EXPECT_TRUE(with_blocks.converged) << with_blocks.message;
  EXPECT_NEAR(with_blocks.final_cost, with_separate.final_cost, 1e-9 * with_separate.final_cost);
  // 12 free poses (the first held by a residual), points, f and k per camera.
  EXPECT_EQ(with_blocks.num_parameters, 12 * 6 + 3 * start.points3D.size() + 12 * 2);
  EXPECT_EQ(with_separate.num_parameters, 11 * 6 + 3 * start.points3D.size() + 12 * 2);
  const Image& first_before = start.images.begin()->second;
  const Image& first_after = blocks.images.begin()->second;
  EXPECT_LT((first_after.cam_from_world.translation - first_before.cam_from_world.translation).norm(), 1e-9);
  EXPECT_LT(first_after.cam_from_world.rotation.angularDistance(first_before.cam_from_world.rotation), 1e-9);
  for (const auto& [image_id, image] : separate.images) {
    EXPECT_LT((blocks.images.at(image_id).CenterInWorld() - image.CenterInWorld()).norm(), 1e-6) << image_id;
  }
  for (const auto& [camera_id, camera] : separate.cameras) {
    EXPECT_NEAR(blocks.cameras.at(camera_id).params[0], camera.params[0], 1e-6 * camera.params[0]);
  }
}

// The same model with its point3D ids in reverse order, so that every sum
// over the observations runs in another order.
Reconstruction WithPointIdsReversed(const Reconstruction& reconstruction) {
  Reconstruction reversed = reconstruction;
  reversed.points3D.clear();
  const point3D_t last = reconstruction.points3D.rbegin()->first;
  for (const auto& [point3D_id, point3D] : reconstruction.points3D) {
    const point3D_t new_id = last + 1 - point3D_id;
    reversed.points3D[new_id] = point3D;
    for (const TrackElement& element : point3D.track) {
      reversed.images.at(element.image_id).points2D[element.point2D_idx].point3D_id = new_id;
    }
  }
  return reversed;
}

// 1/2 sum rho(|r|^2) in plain doubles, in point-id order.
double NaiveCost(const Reconstruction& reconstruction, const ceres::LossFunction* loss) {
  double sum = 0;
  for (const auto& entry : reconstruction.points3D) {
    // A named reference, not a structured binding: C++17 lambdas cannot
    // capture those (clang refuses; gcc allows it as an extension).
    const Point3D& point3D = entry.second;
    for (const TrackElement& element : point3D.track) {
      const Image& image = reconstruction.images.at(element.image_id);
      const Camera& camera = reconstruction.cameras.at(image.camera_id);
      double r[2];
      VisitCameraModel(camera.model_id, [&](auto model) {
        ReprojectionErrorCost<decltype(model), true>(image.points2D[element.point2D_idx].xy)(
            image.cam_from_world.rotation.coeffs().data(), image.cam_from_world.translation.data(),
            point3D.xyz.data(), camera.params.data(), r);
      });
      double rho[3] = {r[0] * r[0] + r[1] * r[1], 1, 0};
      if (loss != nullptr) loss->Evaluate(rho[0], rho);
      sum += rho[0] / 2;
    }
  }
  return sum;
}

// The extended-precision evaluator agrees with a plain double sum to its
// rounding and, unlike it, does not change in the last digit when the terms
// come in another order.
TEST(EvaluateBundleCost, MatchesTheDoubleSumAndIgnoresTheOrderOfTerms) {
  Reconstruction reconstruction;
  std::string error;
  ASSERT_TRUE(ReadBal(test::DataPath("bal/ladybug-49-1800-pre.txt"), &reconstruction, &error)) << error;
  const Reconstruction reversed = WithPointIdsReversed(reconstruction);
  for (const BundleLoss loss : {BundleLoss::kTrivial, BundleLoss::kCauchy}) {
    SCOPED_TRACE(BundleLossName(loss));
    std::unique_ptr<ceres::LossFunction> loss_function;
    if (loss == BundleLoss::kCauchy) loss_function = std::make_unique<ceres::CauchyLoss>(2.0);
    const BundleCost cost = EvaluateBundleCost(reconstruction, loss, 2.0);
    EXPECT_EQ(cost.num_observations, 10863u);
    EXPECT_NEAR(cost.cost, NaiveCost(reconstruction, loss_function.get()), 1e-12 * cost.cost);
    EXPECT_EQ(EvaluateBundleCost(reversed, loss, 2.0).cost, cost.cost);
  }
  EXPECT_NEAR(EvaluateBundleCost(reconstruction).cost, 234519.8, 0.1);
}

// --function-tolerance 1e-16 runs to the optimum in double precision: the
// reported costs are the evaluator's on the written model, and further
// iterations find nothing.
TEST(BundleAdjust, TightToleranceReachesTheOptimumInDoublePrecision) {
  Reconstruction reconstruction;
  std::string error;
  ASSERT_TRUE(ReadBal(test::DataPath("bal/ladybug-49-1800-pre.txt"), &reconstruction, &error)) << error;
  Reconstruction loose = reconstruction;
  const BundleAdjustmentReport loose_report = BundleAdjust(BundleAdjustmentOptions(), &loose);
  BundleAdjustmentOptions options;
  options.function_tolerance = 1e-16;
  const BundleAdjustmentReport report = BundleAdjust(options, &reconstruction);
  ASSERT_TRUE(report.success) << report.message;
  EXPECT_TRUE(report.converged) << report.message;
  EXPECT_GT(report.num_iterations, loose_report.num_iterations);
  EXPECT_LT(report.final_cost, loose_report.final_cost);
  EXPECT_EQ(report.final_cost, EvaluateBundleCost(reconstruction).cost);
  // Five more iterations with every tolerance at zero.
  BundleAdjustmentOptions more;
  more.function_tolerance = more.gradient_tolerance = more.parameter_tolerance = 0;
  more.max_num_iterations = 5;
  Reconstruction continued = reconstruction;
  const BundleAdjustmentReport more_report = BundleAdjust(more, &continued);
  ASSERT_TRUE(more_report.success) << more_report.message;
  EXPECT_EQ(more_report.initial_cost, report.final_cost);
  EXPECT_GT(more_report.final_cost, report.final_cost * (1 - 1e-15));
  EXPECT_LE(more_report.final_cost, more_report.initial_cost);
}

TEST(BundleAdjust, LadybugReachesTheReferenceOptimum) {
  Reconstruction reconstruction;
  std::string error;
  ASSERT_TRUE(ReadBal(test::DataPath("bal/ladybug-49-1800-pre.txt"), &reconstruction, &error)) << error;
  ASSERT_EQ(reconstruction.NumObservations(), 10863u);
  const BundleAdjustmentReport report = BundleAdjust(BundleAdjustmentOptions(), &reconstruction);
  ASSERT_TRUE(report.success) << report.message;
  EXPECT_NEAR(report.initial_cost, 234519.8, 0.1);
  EXPECT_LE(report.final_cost, 3004.4);
  EXPECT_EQ(report.num_observations, 10863u);
  EXPECT_EQ(report.num_observations_behind_camera, 31u);
  EXPECT_EQ(reconstruction.NumObservations(), 10863u);
  EXPECT_EQ(report.linear_solver, "dense_schur");
  EXPECT_NEAR(report.final_rms_px, std::sqrt(2 * report.final_cost / 10863), 1e-9);
}

}  // namespace
}  // namespace mvg
