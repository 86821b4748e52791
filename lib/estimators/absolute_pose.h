// Absolute pose (image registration) from 2D-3D correspondences: LO-RANSAC
// over a PnP solver on undistorted rays, then Ceres refinement of
// cam_from_world (optionally the focal length) on the pixel reprojection
// error of the inliers, as COLMAP's EstimateAbsolutePose + RefineAbsolutePose.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"
#include "lib/robust/ransac.h"

namespace mvg {

enum class PnPMethod { kP3P, kEPnP, kDlt };

struct AbsolutePoseOptions {
  PnPMethod method = PnPMethod::kP3P;
  // Inlier threshold on the reprojection error in pixels (converted to the
  // normalized plane through the camera's focal length for RANSAC).
  double max_error_px = 4.0;
  int min_num_inliers = 10;
  // RANSAC (confidence, trials, minimum inlier ratio, seed); its max_error is
  // set from max_error_px. The Ceres refinement polishes the pose, so local
  // optimization only has to find the inlier set: one EPnP re-estimate per
  // new best suffices.
  RansacOptions ransac = RansacOptions::WithLocalOptimization(1);
  // Refinement (Huber loss, scale = max_error_px).
  bool refine = true;
  bool refine_focal_length = false;
  bool refine_extra_params = false;
  bool refine_aspect_ratio = true;  // AbsolutePoseRefineOptions::refine_aspect_ratio.

  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct AbsolutePoseResult {
  bool success = false;
  Rigid3d cam_from_world;
  Camera camera;                  // Refined when asked, else the input.
  std::vector<char> inlier_mask;  // Reprojection error <= max_error_px after refinement.
  size_t num_inliers = 0;
  size_t num_trials = 0;
  double mean_inlier_error_px = 0;
};

// Unsuccessful (never throws on data) with fewer correspondences or inliers
// than min_num_inliers (at least the solver's sample size), or when no
// sample gives a pose. Throws std::invalid_argument if the sizes differ or
// the camera is invalid.
AbsolutePoseResult EstimateAbsolutePose(const AbsolutePoseOptions& options, const Camera& camera,
                                        const std::vector<Eigen::Vector2d>& points2D_px,
                                        const std::vector<Eigen::Vector3d>& points3D_in_world);

}  // namespace mvg
