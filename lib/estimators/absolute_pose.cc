#include "lib/estimators/absolute_pose.h"

#include <stdexcept>

#include "lib/optim/refine.h"
#include "lib/robust/estimators.h"
#include "lib/robust/ransac.h"

namespace mvg {

void AbsolutePoseOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("AbsolutePoseOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (!(max_error_px > 0) || !std::isfinite(max_error_px)) fail("max_error_px must be > 0", max_error_px);
  if (min_num_inliers < 3) fail("min_num_inliers must be >= 3", min_num_inliers);
  RansacOptions checked = ransac;
  checked.max_error = max_error_px;
  checked.Check();
}

AbsolutePoseResult EstimateAbsolutePose(const AbsolutePoseOptions& options, const Camera& camera,
                                        const std::vector<Eigen::Vector2d>& points2D_px,
                                        const std::vector<Eigen::Vector3d>& points3D_in_world) {
  options.Check();
  if (points2D_px.size() != points3D_in_world.size()) {
    throw std::invalid_argument("EstimateAbsolutePose: " + std::to_string(points2D_px.size()) + " 2D points but " +
                                std::to_string(points3D_in_world.size()) + " 3D points");
  }
  const std::string problem = camera.Validate();
  if (!problem.empty()) throw std::invalid_argument("EstimateAbsolutePose: invalid camera: " + problem);
  AbsolutePoseResult result;
  result.camera = camera;
  const size_t n = points2D_px.size();
  if (n < static_cast<size_t>(options.min_num_inliers)) return result;

  std::vector<Eigen::Vector3d> rays(n);
  for (size_t i = 0; i < n; ++i) rays[i] = camera.CamFromImg(points2D_px[i]);
  RansacOptions ransac = options.ransac;
  ransac.max_error = camera.ImgToNormalizedThreshold(options.max_error_px);
  RansacReport<Rigid3d> report;
  switch (options.method) {
    case PnPMethod::kP3P:
      report = LoRansac<P3PEstimator, EPnPEstimator>(ransac).Estimate(rays, points3D_in_world);
      break;
    case PnPMethod::kEPnP:
      report = LoRansac<EPnPEstimator>(ransac).Estimate(rays, points3D_in_world);
      break;
    case PnPMethod::kDlt:
      report = LoRansac<DltPnPEstimator>(ransac).Estimate(rays, points3D_in_world);
      break;
  }
  result.num_trials = report.num_trials;
  if (!report.success) return result;

  Rigid3d cam_from_world = report.model;
  Camera refined_camera = camera;
  if (options.refine) {
    std::vector<Eigen::Vector2d> in2D;
    std::vector<Eigen::Vector3d> in3D;
    for (size_t i = 0; i < n; ++i) {
      if (report.inlier_mask[i]) {
        in2D.push_back(points2D_px[i]);
        in3D.push_back(points3D_in_world[i]);
      }
    }
    AbsolutePoseRefineOptions refine;
    // Huber at the threshold: least squares (the ML pose under Gaussian
    // noise) on every RANSAC inlier, linear only for a match the refinement
    // pushes beyond the threshold.
    refine.loss = LossFunctionType::kHuber;
    refine.loss_scale = options.max_error_px;
    refine.function_tolerance = 1e-8;
    refine.refine_focal_length = options.refine_focal_length;
    refine.refine_extra_params = options.refine_extra_params;
    refine.refine_aspect_ratio = options.refine_aspect_ratio;
    Rigid3d pose = cam_from_world;
    Camera cam = refined_camera;
    if (RefineAbsolutePose(refine, in2D, in3D, &pose, &cam)) {
      cam_from_world = pose;
      refined_camera = cam;
    }
  }
  // Inliers by the final pose and camera, in pixels.
  result.inlier_mask.assign(n, 0);
  double sum_error = 0;
  for (size_t i = 0; i < n; ++i) {
    const auto xy = refined_camera.ImgFromCam(cam_from_world * points3D_in_world[i]);
    if (!xy) continue;
    const double error = (*xy - points2D_px[i]).norm();
    if (error <= options.max_error_px) {
      result.inlier_mask[i] = 1;
      ++result.num_inliers;
      sum_error += error;
    }
  }
  result.cam_from_world = cam_from_world;
  result.camera = refined_camera;
  result.mean_inlier_error_px = result.num_inliers > 0 ? sum_error / result.num_inliers : 0;
  result.success = result.num_inliers >= static_cast<size_t>(options.min_num_inliers) &&
                   static_cast<double>(result.num_inliers) >= options.ransac.min_inlier_ratio * static_cast<double>(n);
  return result;
}

}  // namespace mvg
