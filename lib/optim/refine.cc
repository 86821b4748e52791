#include "lib/optim/refine.h"

#include <ceres/ceres.h>

#include <Eigen/SVD>
#include <memory>
#include <stdexcept>
#include <utility>

#include "lib/geometry/rotation.h"
#include "lib/optim/camera_manifold.h"
#include "lib/optim/cost_functions.h"

namespace mvg {
namespace {

ceres::LossFunction* CreateLoss(const RefineOptions& options) {
  switch (options.loss) {
    case LossFunctionType::kTrivial: return nullptr;
    case LossFunctionType::kSoftL1: return new ceres::SoftLOneLoss(options.loss_scale);
    case LossFunctionType::kCauchy: return new ceres::CauchyLoss(options.loss_scale);
    case LossFunctionType::kHuber: return new ceres::HuberLoss(options.loss_scale);
  }
  return nullptr;
}

ceres::Problem::Options ProblemOptions() {
  ceres::Problem::Options options;
  // One loss object shared by all residuals, owned by the problem.
  options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return options;
}

bool Solve(const RefineOptions& options, ceres::Problem* problem, RefineSummary* summary) {
  ceres::Solver::Options solver_options;
  solver_options.max_num_iterations = options.max_num_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  // At most a dozen parameters: the normal equations are tiny and far
  // cheaper than a QR of the tall Jacobian.
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, problem, &ceres_summary);
  if (summary != nullptr) {
    summary->initial_cost = ceres_summary.initial_cost;
    summary->final_cost = ceres_summary.final_cost;
    summary->num_iterations = static_cast<int>(ceres_summary.iterations.size());
    summary->message = ceres_summary.message;
  }
  return ceres_summary.IsSolutionUsable() && ceres_summary.final_cost <= ceres_summary.initial_cost;
}

bool AllFinite(const std::vector<Eigen::Vector2d>& points) {
  for (const auto& p : points) {
    if (!p.allFinite()) return false;
  }
  return true;
}

}  // namespace

void RefineOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("RefineOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (!(loss_scale > 0) || !std::isfinite(loss_scale)) fail("loss_scale must be > 0", loss_scale);
  if (max_num_iterations < 1) fail("max_num_iterations must be >= 1", max_num_iterations);
  if (!(function_tolerance >= 0)) fail("function_tolerance must be >= 0", function_tolerance);
  if (!(gradient_tolerance >= 0)) fail("gradient_tolerance must be >= 0", gradient_tolerance);
  if (!(parameter_tolerance >= 0)) fail("parameter_tolerance must be >= 0", parameter_tolerance);
}

ceres::CostFunction* CreateReprojectionErrorCost(CameraModelId model_id, const Eigen::Vector2d& xy) {
  ceres::CostFunction* cost = nullptr;
  if (!VisitCameraModel(model_id, [&](auto model) {
        cost = ReprojectionErrorCost<decltype(model)>::Create(xy);
      })) {
    throw std::invalid_argument("CreateReprojectionErrorCost: unknown camera model id " +
                                std::to_string(static_cast<int>(model_id)));
  }
  return cost;
}

ceres::CostFunction* CreatePoseReprojectionErrorCost(const Camera& camera, const Eigen::Vector2d& xy,
                                                     const Eigen::Vector3d& point3D_in_world) {
  ceres::CostFunction* cost = nullptr;
  if (!VisitCameraModel(camera.model_id, [&](auto model) {
        cost = new PoseReprojectionAnalyticCost<decltype(model)>(xy, point3D_in_world, camera.params.data());
      })) {
    throw std::invalid_argument("CreatePoseReprojectionErrorCost: unknown camera model id " +
                                std::to_string(static_cast<int>(camera.model_id)));
  }
  return cost;
}

ceres::CostFunction* CreatePointReprojectionErrorCost(const Camera& camera, const Eigen::Vector2d& xy,
                                                      const Rigid3d& cam_from_world) {
  ceres::CostFunction* cost = nullptr;
  if (!VisitCameraModel(camera.model_id, [&](auto model) {
        cost = PointReprojectionErrorCost<decltype(model)>::Create(xy, cam_from_world.ToMatrix(), camera.params.data());
      })) {
    throw std::invalid_argument("CreatePointReprojectionErrorCost: unknown camera model id " +
                                std::to_string(static_cast<int>(camera.model_id)));
  }
  return cost;
}

bool SampsonEssentialAnalyticCost::Evaluate(double const* const* parameters, double* residuals,
                                            double** jacobians) const {
  const double x = parameters[0][0], y = parameters[0][1], z = parameters[0][2], w = parameters[0][3];
  const Eigen::Map<const Eigen::Vector3d> t(parameters[1]);
  const Eigen::Matrix3d R = Eigen::Quaterniond(w, x, y, z).toRotationMatrix();
  const Eigen::Matrix3d tx = CrossMatrix(t);
  const Eigen::Matrix3d E = tx * R;
  const Eigen::Vector3d x1(p1_.x(), p1_.y(), 1), x2(p2_.x(), p2_.y(), 1);
  const Eigen::Vector3d Ex1 = E * x1, Etx2 = E.transpose() * x2;
  const double c = x2.dot(Ex1);
  const double d = Ex1[0] * Ex1[0] + Ex1[1] * Ex1[1] + Etx2[0] * Etx2[0] + Etx2[1] * Etx2[1];
  if (!(d > 0)) {
    residuals[0] = 0;
    if (jacobians != nullptr) {
      for (int b = 0; b < 2; ++b) {
        if (jacobians[b] != nullptr) std::fill(jacobians[b], jacobians[b] + (b == 0 ? 4 : 3), 0.0);
      }
    }
    return true;
  }
  const double inv_sqrt_d = 1 / std::sqrt(d);
  residuals[0] = c * inv_sqrt_d;
  if (jacobians == nullptr) return true;
  // G = dr/dE: dc/dE = x2 x1^T; dd/dE_ij = 2 (E x1)_i x1_j [i < 2] + 2 x2_i (E^T x2)_j [j < 2].
  const Eigen::Vector3d a(Ex1[0], Ex1[1], 0), b(Etx2[0], Etx2[1], 0);
  const Eigen::Matrix3d dd = 2 * (a * x1.transpose() + x2 * b.transpose());
  const Eigen::Matrix3d G = inv_sqrt_d * (x2 * x1.transpose()) - (0.5 * c * inv_sqrt_d / d) * dd;
  if (jacobians[0] != nullptr) {
    // dr/dq_k = <G, [t]_x dR_k> = <[t]_x^T G, dR_k>.
    const Eigen::Matrix3d M = tx.transpose() * G;
    Eigen::Matrix3d dR[4];
    QuaternionRotationDerivatives(x, y, z, w, dR);
    for (int k = 0; k < 4; ++k) jacobians[0][k] = M.cwiseProduct(dR[k]).sum();
  }
  if (jacobians[1] != nullptr) {
    // dr/dt_k = <G, [e_k]_x R> = <G R^T, [e_k]_x>.
    const Eigen::Matrix3d N = G * R.transpose();
    jacobians[1][0] = N(2, 1) - N(1, 2);
    jacobians[1][1] = N(0, 2) - N(2, 0);
    jacobians[1][2] = N(1, 0) - N(0, 1);
  }
  return true;
}

bool RefineAbsolutePose(const AbsolutePoseRefineOptions& options,
                        const std::vector<Eigen::Vector2d>& points2D_px,
                        const std::vector<Eigen::Vector3d>& points3D_in_world,
                        Rigid3d* cam_from_world, Camera* camera, RefineSummary* summary) {
  options.Check();
  const bool refine_camera = options.refine_focal_length || options.refine_extra_params;
  const size_t n = points2D_px.size();
  if (n != points3D_in_world.size() || n < (refine_camera ? 6u : 3u)) return false;
  if (!cam_from_world->AllFinite() || !camera->Validate().empty() || !AllFinite(points2D_px)) {
    return false;
  }
  Eigen::Quaterniond rotation = cam_from_world->rotation.normalized();
  Eigen::Vector3d translation = cam_from_world->translation;
  std::vector<double> params = camera->params;
  std::vector<Eigen::Vector3d> points = points3D_in_world;

  std::unique_ptr<ceres::LossFunction> loss(CreateLoss(options));
  ceres::Problem problem(ProblemOptions());
  for (size_t i = 0; i < n; ++i) {
    if (refine_camera) {
      problem.AddResidualBlock(CreateReprojectionErrorCost(camera->model_id, points2D_px[i]), loss.get(),
                               rotation.coeffs().data(), translation.data(), points[i].data(), params.data());
      problem.SetParameterBlockConstant(points[i].data());
    } else {
      problem.AddResidualBlock(CreatePoseReprojectionErrorCost(*camera, points2D_px[i], points[i]), loss.get(),
                               rotation.coeffs().data(), translation.data());
    }
  }
  problem.SetManifold(rotation.coeffs().data(), new ceres::EigenQuaternionManifold);
  if (refine_camera) {
    CameraRefinement refinement;
    refinement.focal_length = true;  // At least one of the two is refined.
    refinement.principal_point = refinement.extra_params = options.refine_extra_params;
    refinement.aspect_ratio = options.refine_aspect_ratio;
    CameraTangent tangent = CameraTangentOf(*camera, refinement);
    if (tangent.free.size() < params.size()) {
      problem.SetManifold(params.data(), new CameraParamsManifold(static_cast<int>(params.size()), std::move(tangent)));
    }
  }
  if (!Solve(options, &problem, summary)) return false;
  Camera refined = *camera;
  refined.params = params;
  if (!refined.Validate().empty() || !rotation.coeffs().allFinite() || !translation.allFinite()) {
    return false;
  }
  *cam_from_world = Rigid3d(rotation.normalized(), translation);
  *camera = refined;
  return true;
}

bool RefineRelativePose(const RefineOptions& options, const std::vector<Eigen::Vector2d>& points1,
                        const std::vector<Eigen::Vector2d>& points2, Rigid3d* cam2_from_cam1,
                        RefineSummary* summary) {
  options.Check();
  if (points1.size() != points2.size() || points1.size() < 5) return false;
  if (!cam2_from_cam1->AllFinite() || !AllFinite(points1) || !AllFinite(points2)) return false;
  const double t_norm = cam2_from_cam1->translation.norm();
  if (!(t_norm > 0)) return false;
  Eigen::Quaterniond rotation = cam2_from_cam1->rotation.normalized();
  Eigen::Vector3d translation = cam2_from_cam1->translation / t_norm;
  std::unique_ptr<ceres::LossFunction> loss(CreateLoss(options));
  ceres::Problem problem(ProblemOptions());
  for (size_t i = 0; i < points1.size(); ++i) {
    problem.AddResidualBlock(new SampsonEssentialAnalyticCost(points1[i], points2[i]), loss.get(),
                             rotation.coeffs().data(), translation.data());
  }
  problem.SetManifold(rotation.coeffs().data(), new ceres::EigenQuaternionManifold);
  problem.SetManifold(translation.data(), new ceres::SphereManifold<3>);
  if (!Solve(options, &problem, summary)) return false;
  if (!rotation.coeffs().allFinite() || !translation.allFinite()) return false;
  *cam2_from_cam1 = Rigid3d(rotation.normalized(), translation.normalized());
  return true;
}

bool RefineFundamentalMatrix(const RefineOptions& options,
                             const std::vector<Eigen::Vector2d>& points1,
                             const std::vector<Eigen::Vector2d>& points2, Eigen::Matrix3d* F,
                             RefineSummary* summary) {
  options.Check();
  if (points1.size() != points2.size() || points1.size() < 7) return false;
  if (!F->allFinite() || !AllFinite(points1) || !AllFinite(points2)) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(*F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sigma = svd.singularValues();
  if (!(sigma(0) > 0)) return false;
  Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  // The third singular value is dropped, so the sign of the third columns is
  // free: use it to make U and V rotations.
  if (U.determinant() < 0) U.col(2) *= -1;
  if (V.determinant() < 0) V.col(2) *= -1;
  Eigen::Quaterniond qu(U), qv(V);
  double s = sigma(1) / sigma(0);
  std::unique_ptr<ceres::LossFunction> loss(CreateLoss(options));
  ceres::Problem problem(ProblemOptions());
  for (size_t i = 0; i < points1.size(); ++i) {
    problem.AddResidualBlock(SampsonFundamentalCost::Create(points1[i], points2[i]), loss.get(),
                             qu.coeffs().data(), qv.coeffs().data(), &s);
  }
  problem.SetManifold(qu.coeffs().data(), new ceres::EigenQuaternionManifold);
  problem.SetManifold(qv.coeffs().data(), new ceres::EigenQuaternionManifold);
  if (!Solve(options, &problem, summary)) return false;
  const Eigen::Matrix3d refined =
      SampsonFundamentalCost::F(qu.coeffs().data(), qv.coeffs().data(), &s);
  if (!refined.allFinite() || !(refined.norm() > 0)) return false;
  *F = refined / refined.norm();
  return true;
}

bool RefineHomography(const RefineOptions& options, const std::vector<Eigen::Vector2d>& points1,
                      const std::vector<Eigen::Vector2d>& points2, Eigen::Matrix3d* H,
                      RefineSummary* summary) {
  options.Check();
  if (points1.size() != points2.size() || points1.size() < 4) return false;
  if (!H->allFinite() || !(H->norm() > 0) || !AllFinite(points1) || !AllFinite(points2)) {
    return false;
  }
  Eigen::Matrix3d h = *H / H->norm();
  std::unique_ptr<ceres::LossFunction> loss(CreateLoss(options));
  ceres::Problem problem(ProblemOptions());
  for (size_t i = 0; i < points1.size(); ++i) {
    problem.AddResidualBlock(HomographyTransferCost::Create(points1[i], points2[i]), loss.get(),
                             h.data());
  }
  problem.SetManifold(h.data(), new ceres::SphereManifold<9>);
  if (!Solve(options, &problem, summary)) return false;
  if (!h.allFinite()) return false;
  *H = h / h.norm();
  return true;
}

bool RefinePoint3D(const RefineOptions& options, const std::vector<const Camera*>& cameras,
                   const std::vector<Rigid3d>& cams_from_world,
                   const std::vector<Eigen::Vector2d>& points2D_px, Eigen::Vector3d* point3D_in_world,
                   RefineSummary* summary) {
  options.Check();
  const size_t n = cameras.size();
  if (n < 2 || cams_from_world.size() != n || points2D_px.size() != n) return false;
  if (!point3D_in_world->allFinite()) return false;
  for (size_t i = 0; i < n; ++i) {
    if ((cams_from_world[i] * *point3D_in_world).z() <= 0) return false;
  }
  Eigen::Vector3d point = *point3D_in_world;
  std::unique_ptr<ceres::LossFunction> loss(CreateLoss(options));
  ceres::Problem problem(ProblemOptions());
  for (size_t i = 0; i < n; ++i) {
    problem.AddResidualBlock(CreatePointReprojectionErrorCost(*cameras[i], points2D_px[i], cams_from_world[i]),
                             loss.get(), point.data());
  }
  if (!Solve(options, &problem, summary)) return false;
  if (!point.allFinite()) return false;
  *point3D_in_world = point;
  return true;
}

}  // namespace mvg
