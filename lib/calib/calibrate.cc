#include "lib/calib/calibrate.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "lib/geometry/rotation.h"
#include "lib/solvers/calibration.h"
#include "lib/solvers/resection.h"
#include "lib/util/text.h"

namespace mvg {
namespace {

// Reprojection of a target point. Parameter blocks, in order:
//   cam_from_target rotation, Eigen quaternion coefficients (x, y, z, w) [4],
//   cam_from_target translation [3],
//   camera params in the model's COLMAP order [Model::kNumParams].
// With aspect > 0, fy is taken as aspect * fx (params[1] is held constant).
// (Only aspect 1, square pixels, is used today.)
template <typename Model>
struct TargetReprojectionCost {
  TargetReprojectionCost(const Eigen::Vector2d& observed_px, const Eigen::Vector3d& point_in_target,
                         double aspect)
      : observed_px(observed_px), point_in_target(point_in_target), aspect(aspect) {}

  template <typename T>
  bool operator()(const T* rotation_coeffs, const T* translation, const T* params, T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(rotation_coeffs);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(translation);
    const Eigen::Matrix<T, 3, 1> point_in_cam = rotation * point_in_target.cast<T>() + t;
    T tied[Model::kNumParams];
    for (int i = 0; i < Model::kNumParams; ++i) tied[i] = params[i];
    if (aspect > 0) tied[1] = T(aspect) * params[0];
    T x, y;
    if (!Model::ImgFromCam(tied, point_in_cam[0], point_in_cam[1], point_in_cam[2], &x, &y)) {
      return false;
    }
    residuals[0] = x - T(observed_px.x());
    residuals[1] = y - T(observed_px.y());
    return true;
  }

  const Eigen::Vector2d observed_px;
  const Eigen::Vector3d point_in_target;
  const double aspect;
};

bool IsPlanar(const std::vector<CalibrationView>& views) {
  for (const CalibrationView& view : views) {
    for (const Eigen::Vector3d& X : view.target_points) {
      if (X.z() != 0) return false;
    }
  }
  return true;
}

// Params of the model from a pinhole K, zero distortion.
Camera CameraFromK(const CalibrationOptions& options, const Eigen::Matrix3d& K) {
  Camera camera = Camera::CreateDefault(1, options.model_id, 0.5 * (K(0, 0) + K(1, 1)),
                                        options.width, options.height);
  if (camera.NumFocalParams() == 2 && !options.fix_aspect_ratio) {
    camera.params[0] = K(0, 0);
    camera.params[1] = K(1, 1);
  }
  if (!options.fix_principal_point) {
    camera.params[camera.NumFocalParams()] = K(0, 2);
    camera.params[camera.NumFocalParams() + 1] = K(1, 2);
  }
  return camera;
}

std::vector<int> ConstantParams(const CalibrationOptions& options, const Camera& camera) {
  std::vector<int> constant;
  const int nf = camera.NumFocalParams();
  if (options.fix_aspect_ratio && nf == 2) constant.push_back(1);
  if (options.fix_principal_point) {
    constant.push_back(nf);
    constant.push_back(nf + 1);
  }
  if (options.zero_tangential &&
      (options.model_id == CameraModelId::kOpenCV || options.model_id == CameraModelId::kFullOpenCV)) {
    constant.push_back(6);
    constant.push_back(7);
  }
  return constant;
}

template <typename Model>
ceres::CostFunction* MakeCost(const Eigen::Vector2d& observed, const Eigen::Vector3d& X, double aspect) {
  return new ceres::AutoDiffCostFunction<TargetReprojectionCost<Model>, 2, 4, 3, Model::kNumParams>(
      new TargetReprojectionCost<Model>(observed, X, aspect));
}

// One Levenberg-Marquardt run over the inliers, and the problem it solved,
// kept for the covariance. Members are declared so that the problem is
// destroyed before the manifolds it borrows.
struct Refinement {
  bool converged = false;
  int num_iterations = 0;
  size_t num_residuals = 0;
  double final_cost = 0;
  int num_effective_parameters = 0;
  double aspect = 0;
  double* params = nullptr;
  std::unique_ptr<ceres::EigenQuaternionManifold> quaternion_manifold;
  std::unique_ptr<ceres::SubsetManifold> subset;
  std::unique_ptr<ceres::Problem> problem;
};

// Poses are eliminated by the Schur complement (each touches only the
// intrinsics), so the reduced system is as small as the camera's params.
std::unique_ptr<Refinement> Refine(const std::vector<CalibrationView>& views,
                                   const std::vector<std::vector<char>>& inliers, const CalibrationOptions& options,
                                   Camera* camera, std::vector<Rigid3d>* cams_from_target) {
  auto refinement = std::make_unique<Refinement>();
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  refinement->quaternion_manifold = std::make_unique<ceres::EigenQuaternionManifold>();
  refinement->problem = std::make_unique<ceres::Problem>(problem_options);
  ceres::Problem& problem = *refinement->problem;
  const int nf = camera->NumFocalParams();
  const double aspect = options.fix_aspect_ratio && nf == 2 ? 1.0 : 0.0;
  refinement->aspect = aspect;
  double* params = camera->params.data();
  refinement->params = params;
  for (size_t v = 0; v < views.size(); ++v) {
    Rigid3d& cam_from_target = (*cams_from_target)[v];
    for (size_t k = 0; k < views[v].points2D_px.size(); ++k) {
      if (!inliers[v][k]) continue;
      ceres::CostFunction* cost = nullptr;
      VisitCameraModel(camera->model_id, [&](auto model) {
        cost = MakeCost<decltype(model)>(views[v].points2D_px[k], views[v].target_points[k], aspect);
      });
      problem.AddResidualBlock(cost, nullptr, cam_from_target.rotation.coeffs().data(),
                               cam_from_target.translation.data(), params);
      refinement->num_residuals += 2;
    }
    if (problem.HasParameterBlock(cam_from_target.rotation.coeffs().data())) {
      problem.SetManifold(cam_from_target.rotation.coeffs().data(), refinement->quaternion_manifold.get());
    }
  }
  const std::vector<int> constant = ConstantParams(options, *camera);
  if (!constant.empty()) {
    refinement->subset = std::make_unique<ceres::SubsetManifold>(camera->params.size(), constant);
    problem.SetManifold(params, refinement->subset.get());
  }
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = 1e-15;
  solver_options.gradient_tolerance = 1e-15;
  solver_options.parameter_tolerance = 1e-15;
  solver_options.num_threads = 1;  // Bit-identical results whatever --threads is.
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  if (aspect > 0) camera->params[1] = aspect * camera->params[0];
  refinement->converged = summary.IsSolutionUsable();
  refinement->num_iterations = static_cast<int>(summary.iterations.size());
  refinement->final_cost = summary.final_cost;
  refinement->num_effective_parameters = summary.num_effective_parameters;
  return refinement;
}

// 1-sigma standard deviations of the camera params at the refinement's
// solution: Ceres' covariance (which assumes unit-variance residuals) scaled
// by the residual variance 2 cost / (residuals - effective params); 0 for
// fixed params, and all 0 when the covariance is rank deficient.
std::vector<double> ParamStddevs(Refinement* refinement, const Camera& camera) {
  const int n = static_cast<int>(camera.params.size());
  std::vector<double> stddevs(n, 0.0);
  const double* params = refinement->params;
  const std::vector<std::pair<const double*, const double*>> blocks = {{params, params}};
  // Sparse QR of the Jacobian is several times faster than the dense SVD
  // (which took two thirds of a calibration's time) but needs full rank;
  // a rank-deficient problem falls back to the SVD's pseudo-inverse.
  ceres::Covariance::Options sparse_options;
  sparse_options.algorithm_type = ceres::SPARSE_QR;
  sparse_options.num_threads = 1;
  ceres::Covariance::Options dense_options;
  dense_options.algorithm_type = ceres::DENSE_SVD;
  dense_options.null_space_rank = -1;
  dense_options.num_threads = 1;
  ceres::Covariance sparse(sparse_options), dense(dense_options);
  ceres::Covariance* covariance = &sparse;
  if (!sparse.Compute(blocks, refinement->problem.get())) {
    covariance = &dense;
    if (!dense.Compute(blocks, refinement->problem.get())) return stddevs;
  }
  Eigen::MatrixXd cov(n, n);
  covariance->GetCovarianceBlock(params, params, cov.data());
  const int dof = static_cast<int>(refinement->num_residuals) - refinement->num_effective_parameters;
  const double variance = dof > 0 ? 2 * refinement->final_cost / dof : 0;
  for (int i = 0; i < n; ++i) stddevs[i] = std::sqrt(std::max(0.0, cov(i, i) * variance));
  if (refinement->aspect > 0) stddevs[1] = refinement->aspect * stddevs[0];
  return stddevs;
}

void ComputeResiduals(const std::vector<CalibrationView>& views, const Camera& camera,
                      const std::vector<Rigid3d>& cams_from_target, CalibrationResult* result) {
  result->residuals_px.assign(views.size(), {});
  for (size_t v = 0; v < views.size(); ++v) {
    for (size_t k = 0; k < views[v].points2D_px.size(); ++k) {
      const auto xy = camera.ImgFromCam(cams_from_target[v] * views[v].target_points[k]);
      const double inf = std::numeric_limits<double>::infinity();
      result->residuals_px[v].push_back(xy ? Eigen::Vector2d(*xy - views[v].points2D_px[k])
                                           : Eigen::Vector2d(inf, inf));
    }
  }
}

double RmsOverInliers(const CalibrationResult& result, std::vector<double>* per_view) {
  double sum = 0;
  size_t count = 0;
  per_view->assign(result.residuals_px.size(), 0);
  for (size_t v = 0; v < result.residuals_px.size(); ++v) {
    double view_sum = 0;
    size_t view_count = 0;
    for (size_t k = 0; k < result.residuals_px[v].size(); ++k) {
      if (!result.inlier_masks[v][k]) continue;
      view_sum += result.residuals_px[v][k].squaredNorm();
      ++view_count;
    }
    (*per_view)[v] = view_count ? std::sqrt(view_sum / view_count) : 0;
    sum += view_sum;
    count += view_count;
  }
  return count ? std::sqrt(sum / count) : 0;
}

bool InitializePlanar(const std::vector<CalibrationView>& views, const CalibrationOptions& options,
                      Camera* camera, std::vector<Rigid3d>* cams_from_target, std::string* error) {
  std::vector<std::vector<Eigen::Vector2d>> points2D(views.size()), target_xy(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    points2D[v] = views[v].points2D_px;
    for (const Eigen::Vector3d& X : views[v].target_points) target_xy[v].push_back(X.head<2>());
  }
  Eigen::Matrix3d K;
  if (!CalibrateZhang(points2D, target_xy, &K, cams_from_target, /*zero_skew=*/true) ||
      !K.allFinite()) {
    *error = "degenerate view set: Zhang's method found no calibration (are all target planes "
             "parallel, or the board moved without tilting?)";
    return false;
  }
  // Zhang's closed form can return a K for nearly parallel planes that is
  // pure noise; require the planes to spread in orientation.
  double spread_deg = 0;
  for (size_t a = 0; a < cams_from_target->size(); ++a) {
    for (size_t b = a + 1; b < cams_from_target->size(); ++b) {
      const Eigen::Vector3d na = (*cams_from_target)[a].rotation * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d nb = (*cams_from_target)[b].rotation * Eigen::Vector3d::UnitZ();
      spread_deg = std::max(spread_deg, AngleBetweenDeg(na, nb));
    }
  }
  if (spread_deg < options.min_plane_spread_deg) {
    *error = "degenerate view set: all target planes are within " + std::to_string(spread_deg) +
             " degrees of each other; tilt the board between views";
    return false;
  }
  *camera = CameraFromK(options, K);
  return true;
}

bool InitializeDlt(const std::vector<CalibrationView>& views, const CalibrationOptions& options,
                   Camera* camera, std::vector<Rigid3d>* cams_from_target, std::string* error) {
  std::vector<Eigen::Matrix3d> Ks;
  cams_from_target->assign(views.size(), Rigid3d());
  for (size_t v = 0; v < views.size(); ++v) {
    Eigen::Matrix3x4d P;
    Eigen::Matrix3d K;
    if (!ResectionDlt(views[v].points2D_px, views[v].target_points, &P) ||
        !DecomposeProjectionMatrix(P, &K, &(*cams_from_target)[v])) {
      *error = "view " + views[v].name + ": DLT resectioning failed (are its target points coplanar?)";
      return false;
    }
    Ks.push_back(K);
  }
  // The element-wise median of the per-view K is robust to one poor view.
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 2; ++i) {
    for (int j = i; j < 3; ++j) {
      std::vector<double> values;
      for (const Eigen::Matrix3d& Kv : Ks) values.push_back(Kv(i, j));
      std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
      K(i, j) = values[values.size() / 2];
    }
  }
  *camera = CameraFromK(options, K);
  return true;
}

}  // namespace

void CalibrationOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("CalibrationOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (NumParamsOfModel(model_id) < 0) fail("model_id is not a known camera model", static_cast<int>(model_id));
  if (width == 0) fail("width must be > 0", 0);
  if (height == 0) fail("height must be > 0", 0);
  if (!(outlier_threshold_px >= 0) || !std::isfinite(outlier_threshold_px))
    fail("outlier_threshold_px must be >= 0 (0: from the data)", outlier_threshold_px);
  if (!(min_outlier_threshold_px >= 0)) fail("min_outlier_threshold_px must be >= 0", min_outlier_threshold_px);
  if (max_outlier_rounds < 0) fail("max_outlier_rounds must be >= 0", max_outlier_rounds);
  if (max_iterations < 1) fail("max_iterations must be >= 1", max_iterations);
  if (!(min_plane_spread_deg >= 0)) fail("min_plane_spread_deg must be >= 0", min_plane_spread_deg);
}

CalibrationResult Calibrate(const std::vector<CalibrationView>& views, const CalibrationOptions& options) {
  options.Check();
  CalibrationResult result;
  const bool planar = IsPlanar(views);
  const size_t min_points = planar ? 4 : 6;
  for (const CalibrationView& view : views) {
    if (view.points2D_px.size() != view.target_points.size()) {
      result.error = "view " + view.name + ": " + std::to_string(view.points2D_px.size()) +
                     " image points but " + std::to_string(view.target_points.size()) + " target points";
      return result;
    }
    if (view.points2D_px.size() < min_points) {
      result.error = "view " + view.name + " has " + std::to_string(view.points2D_px.size()) +
                     " points, fewer than the " + std::to_string(min_points) + " needed";
      return result;
    }
    for (size_t k = 0; k < view.points2D_px.size(); ++k) {
      if (!view.points2D_px[k].allFinite() || !view.target_points[k].allFinite()) {
        result.error = "view " + view.name + " point " + std::to_string(k) + " is not finite";
        return result;
      }
    }
  }
  const size_t min_views = planar ? 3 : 1;
  if (views.size() < min_views) {
    result.error = "need at least " + std::to_string(min_views) + (planar ? " views of a planar target" : " view") +
                   ", got " + std::to_string(views.size());
    return result;
  }
  Camera camera;
  std::vector<Rigid3d> cams_from_target;
  const bool initialized = planar ? InitializePlanar(views, options, &camera, &cams_from_target, &result.error)
                                  : InitializeDlt(views, options, &camera, &cams_from_target, &result.error);
  if (!initialized) return result;
  result.initialization = planar ? "zhang" : "dlt";
  result.inlier_masks.assign(views.size(), {});
  for (size_t v = 0; v < views.size(); ++v) result.inlier_masks[v].assign(views[v].points2D_px.size(), 1);
  ComputeResiduals(views, camera, cams_from_target, &result);
  result.initial_rms_px = RmsOverInliers(result, &result.view_rms_px);

  // Each round solves over the current inliers; the loop ends on a round
  // whose inliers it keeps, so the last round's problem is the final one.
  std::unique_ptr<Refinement> refinement;
  for (int round = 0;; ++round) {
    const bool last = round >= options.max_outlier_rounds;
    refinement = Refine(views, result.inlier_masks, options, &camera, &cams_from_target);
    result.num_iterations += refinement->num_iterations;
    if (!refinement->converged) {
      result.error = "refinement failed to converge";
      return result;
    }
    ComputeResiduals(views, camera, cams_from_target, &result);
    if (last) break;
    // Reject corners far beyond the inlier noise level, and take back
    // corners rejected earlier that fit the improved model.
    std::vector<double> norms;
    for (size_t v = 0; v < views.size(); ++v) {
      for (size_t k = 0; k < views[v].points2D_px.size(); ++k) {
        if (result.inlier_masks[v][k]) norms.push_back(result.residuals_px[v][k].norm());
      }
    }
    std::nth_element(norms.begin(), norms.begin() + norms.size() / 2, norms.end());
    const double sigma = norms[norms.size() / 2] / 1.1774;
    const double threshold = options.outlier_threshold_px > 0
                                 ? options.outlier_threshold_px
                                 : std::max(options.min_outlier_threshold_px, 5 * sigma);
    bool changed = false;
    for (size_t v = 0; v < views.size(); ++v) {
      for (size_t k = 0; k < views[v].points2D_px.size(); ++k) {
        const char inlier = result.residuals_px[v][k].norm() <= threshold;
        if (inlier != result.inlier_masks[v][k]) {
          result.inlier_masks[v][k] = inlier;
          changed = true;
        }
      }
    }
    // A threshold below the corner noise rejects nearly everything; the
    // views left without corners then drop out of the problem (a glog abort
    // in the covariance, #16) or the camera rests on a handful of corners.
    size_t num_kept = 0, num_corners = 0;
    char sigma_text[32];
    std::snprintf(sigma_text, sizeof(sigma_text), "%.3g", sigma);
    for (size_t v = 0; v < views.size(); ++v) {
      const size_t kept = std::count(result.inlier_masks[v].begin(), result.inlier_masks[v].end(), 1);
      if (kept < min_points) {
        result.error = "outlier rejection at " + FormatDouble(threshold) + " px leaves view " + views[v].name +
                       " " + std::to_string(kept) + " of its " + std::to_string(views[v].points2D_px.size()) +
                       " corners (fewer than " + std::to_string(min_points) +
                       "): the threshold is below the corner noise (sigma " + sigma_text + " px)";
        return result;
      }
      num_kept += kept;
      num_corners += views[v].points2D_px.size();
    }
    if (2 * num_kept < num_corners) {
      result.error = "outlier rejection at " + FormatDouble(threshold) + " px keeps " + std::to_string(num_kept) +
                     " of " + std::to_string(num_corners) + " corners, fewer than half: the threshold is below " +
                     "the corner noise (sigma " + sigma_text + " px)";
      return result;
    }
    if (!changed) break;
  }
  // Covariance at the final solution, from the last round's problem.
  result.param_stddevs = ParamStddevs(refinement.get(), camera);
  for (size_t v = 0; v < views.size(); ++v) {
    for (size_t k = 0; k < views[v].points2D_px.size(); ++k) {
      if (!result.inlier_masks[v][k]) {
        result.rejected.push_back({v, k, result.residuals_px[v][k].norm()});
      } else {
        ++result.num_inliers;
      }
    }
  }
  result.rms_px = RmsOverInliers(result, &result.view_rms_px);
  result.camera = camera;
  result.cams_from_target = cams_from_target;
  const std::string problem = camera.Validate();
  if (!problem.empty()) {
    result.error = "calibration produced an invalid camera: " + problem;
    return result;
  }
  result.success = true;
  return result;
}

double MaxProjectionDifferencePx(const Camera& a, const Camera& b, double step_px, bool fit_rotation) {
  std::vector<Eigen::Vector2d> grid;
  for (double y = 0;; y = std::min<double>(y + step_px, a.height)) {
    for (double x = 0;; x = std::min<double>(x + step_px, a.width)) {
      grid.emplace_back(x, y);
      if (x >= a.width) break;
    }
    if (y >= a.height) break;
  }
  return MaxProjectionDifferencePx(a, b, grid, fit_rotation);
}

double MaxProjectionDifferencePx(const Camera& a, const Camera& b, const std::vector<Eigen::Vector2d>& grid,
                                 bool fit_rotation) {
  Eigen::Matrix3d b_from_a = Eigen::Matrix3d::Identity();
  if (fit_rotation) {
    Eigen::Matrix3d correlation = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector2d& xy : grid) {
      correlation += b.CamFromImg(xy).normalized() * a.CamFromImg(xy).normalized().transpose();
    }
    b_from_a = ProjectToRotation(correlation);
  }
  double max_difference = 0;
  for (const Eigen::Vector2d& xy : grid) {
    const auto projected = b.ImgFromCam(b_from_a * a.CamFromImg(xy));
    max_difference = std::max(max_difference, projected ? (*projected - xy).norm()
                                                        : std::numeric_limits<double>::infinity());
  }
  return max_difference;
}

}  // namespace mvg
