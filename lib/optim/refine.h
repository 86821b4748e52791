// Nonlinear refinement with Ceres on proper manifolds (quaternions, unit
// translation directions, the rank-2 fundamental manifold, the projective
// sphere of homographies), each minimizing a robust loss of the residuals of
// cost_functions.h over the given correspondences (callers pass inliers).
//
// Every refiner returns false, leaving its output untouched, when the input
// is too small or inconsistent (sizes differ), the initial value is not
// finite, or Ceres reports failure; otherwise the refined value (which never
// costs more than the initial one) is written back.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"

namespace mvg {

enum class LossFunctionType { kTrivial, kSoftL1, kCauchy, kHuber };

struct RefineOptions {
  // Robust loss rho(r^2) with scale `loss_scale` in the residuals' units
  // (pixels for reprojection, normalized units for the relative pose).
  LossFunctionType loss = LossFunctionType::kCauchy;
  double loss_scale = 1.0;
  int max_num_iterations = 100;
  double function_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-12;

  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct RefineSummary {
  double initial_cost = 0;  // Ceres cost (1/2 sum rho) before and after.
  double final_cost = 0;
  int num_iterations = 0;
  std::string message;
};

struct AbsolutePoseRefineOptions : RefineOptions {
  // Also refine the focal length(s) of the camera (at least 6 points), or all
  // its parameters (principal point and distortion too).
  bool refine_focal_length = false;
  bool refine_extra_params = false;
  // With either: a model's two focal lengths move apart; false: fy follows
  // fx at the ratio it has (CameraRefinement::aspect_ratio).
  bool refine_aspect_ratio = true;
};

// min over cam_from_world (and optionally camera params) of
// sum_i rho(|ImgFromCam(camera, cam_from_world * X_i) - x_i|^2), pixels.
// Needs >= 3 points (6 when refining camera parameters).
bool RefineAbsolutePose(const AbsolutePoseRefineOptions& options,
                        const std::vector<Eigen::Vector2d>& points2D_px,
                        const std::vector<Eigen::Vector3d>& points3D_in_world,
                        Rigid3d* cam_from_world, Camera* camera,
                        RefineSummary* summary = nullptr);

// min over cam2_from_cam1 = (R, t), |t| = 1, of sum_i rho(Sampson_i^2) on
// the normalized image plane; points are normalized coordinates (x/z, y/z).
// Needs >= 5 correspondences; the refined translation has unit norm.
bool RefineRelativePose(const RefineOptions& options, const std::vector<Eigen::Vector2d>& points1,
                        const std::vector<Eigen::Vector2d>& points2, Rigid3d* cam2_from_cam1,
                        RefineSummary* summary = nullptr);

// min over rank-2 F of sum_i rho(Sampson_i^2) in the points' units (pixels).
// Needs >= 7 correspondences; the result has Frobenius norm 1 and rank 2.
bool RefineFundamentalMatrix(const RefineOptions& options,
                             const std::vector<Eigen::Vector2d>& points1,
                             const std::vector<Eigen::Vector2d>& points2, Eigen::Matrix3d* F,
                             RefineSummary* summary = nullptr);

// min over H (|H|_F = 1) of sum_i rho(|x2_i - dehomog(H x1_i)|^2).
// Needs >= 4 correspondences; the result has Frobenius norm 1.
bool RefineHomography(const RefineOptions& options, const std::vector<Eigen::Vector2d>& points1,
                      const std::vector<Eigen::Vector2d>& points2, Eigen::Matrix3d* H,
                      RefineSummary* summary = nullptr);

// Multi-view point: min over X of sum_i rho(|ImgFromCam(camera_i,
// cam_from_world_i * X) - x_i|^2) with poses and cameras fixed. Needs >= 2
// views; fails (false) if X is behind any camera at the start.
bool RefinePoint3D(const RefineOptions& options, const std::vector<const Camera*>& cameras,
                   const std::vector<Rigid3d>& cams_from_world,
                   const std::vector<Eigen::Vector2d>& points2D_px, Eigen::Vector3d* point3D_in_world,
                   RefineSummary* summary = nullptr);

}  // namespace mvg
