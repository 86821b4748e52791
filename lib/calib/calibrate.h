// Camera calibration from views of a known target: initialization by Zhang's
// method (planar targets) or DLT resectioning (3D targets), then
// Levenberg-Marquardt over all intrinsics of a COLMAP camera model and all
// target poses, with rejection of single outlying corners.
//
// Minimizes sum over views v and inlier corners k of
//   || ImgFromCam(params, cam_from_target_v * X_k) - x_vk ||^2   (pixels),
// the reprojection error in COLMAP's pixel convention.
// References: Zhang, PAMI 2000; Hartley & Zisserman 2nd ed., 7.1 and 6.2.4.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"

namespace mvg {

struct CalibrationView {
  std::string name;
  std::vector<Eigen::Vector2d> points2D_px;    // Observed, COLMAP pixel convention.
  std::vector<Eigen::Vector3d> target_points;  // Same order; z = 0 for planar targets.
};

struct CalibrationOptions {
  CameraModelId model_id = CameraModelId::kOpenCV;
  uint64_t width = 0;
  uint64_t height = 0;
  bool fix_aspect_ratio = false;     // Square pixels: fy = fx, for two-focal models.
  bool zero_tangential = false;      // p1 = p2 = 0 (OPENCV, FULL_OPENCV).
  bool fix_principal_point = false;  // cx, cy at the image centre.
  // A corner whose residual exceeds this is rejected (and taken back in a
  // later round if it fits the refined model); 0 picks it from the
  // data: max(min_outlier_threshold_px, 5 sigma), sigma robustly estimated
  // from the median residual (Rayleigh: median = 1.1774 sigma).
  double outlier_threshold_px = 0;
  double min_outlier_threshold_px = 0.25;
  int max_outlier_rounds = 3;
  int max_iterations = 200;
  // Views whose target planes are all within this angle of each other are a
  // degenerate set for planar calibration.
  double min_plane_spread_deg = 5.0;

  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct RejectedCorner {
  size_t view = 0;
  size_t index = 0;
  double residual_px = 0;
};

struct CalibrationResult {
  bool success = false;
  std::string error;  // Why, when !success.
  Camera camera;
  std::vector<Rigid3d> cams_from_target;            // Per view.
  std::vector<double> view_rms_px;                  // Per view, inliers.
  std::vector<std::vector<Eigen::Vector2d>> residuals_px;  // Per view and corner (all corners).
  std::vector<std::vector<char>> inlier_masks;      // Per view and corner.
  std::vector<RejectedCorner> rejected;
  double rms_px = 0;          // sqrt(mean |r|^2) over inliers, OpenCV's definition.
  double initial_rms_px = 0;  // After initialization, before refinement.
  std::vector<double> param_stddevs;  // 1-sigma, from the covariance scaled by the residual variance; 0 for fixed.
  size_t num_inliers = 0;
  int num_iterations = 0;
  std::string initialization;  // "zhang" or "dlt".
};

// Throws std::invalid_argument for invalid options (options.Check()).
// `views` with fewer than 4 points (planar) or 6 (3D) are an error; the
// caller skips views it could not detect. Needs 3 planar views (2 with zero
// skew suffice for Zhang, but 3 are required here so that distortion is
// constrained) or 1 3D view.
CalibrationResult Calibrate(const std::vector<CalibrationView>& views,
                            const CalibrationOptions& options);

// Largest pixel distance between the two cameras' projections of the rays of
// camera a over a grid covering a's image (step_px apart, edges included):
// for each pixel x, | ImgFromCam_b(R * CamFromImg_a(x)) - x |, with R the
// identity (fit_rotation = false) or, as mrcal compares intrinsics, the
// rotation that best aligns b's rays with a's (Kabsch on the unit rays of
// the same grid): a small rotation of the camera frame is unobservable from
// intrinsics alone and trades off with the principal point, so two equally
// good calibrations differ by one.
// Reference: mrcal documentation, "Differencing intrinsics".
double MaxProjectionDifferencePx(const Camera& a, const Camera& b, double step_px = 16,
                                 bool fit_rotation = false);
// The same over the given pixels of camera a (e.g. where the target was seen).
double MaxProjectionDifferencePx(const Camera& a, const Camera& b, const std::vector<Eigen::Vector2d>& pixels,
                                 bool fit_rotation);

}  // namespace mvg
