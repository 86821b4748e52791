// Two-view geometry as COLMAP's geometric verification does it
// (colmap/estimators/two_view_geometry.cc): robust E (calibrated) or F
// (uncalibrated) and H, a configuration from their inlier counts, the inlier
// matches, and cam2_from_cam1 from E (or from H for planar and panoramic
// scenes), refined by Ceres on the Sampson error.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/robust/ransac.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {

enum class TwoViewMethod {
  kFivePoint,   // E by the 5-point solver (calibrated)
  kEightPoint,  // E by the linear 8-point solver (calibrated)
  kSevenPoint,  // F by the 7-point solver; E = K2^T F K1 when calibrated
  kAuto,        // COLMAP: 5-point E, 7-point F and H, classified together
};

struct TwoViewGeometryOptions {
  TwoViewMethod method = TwoViewMethod::kAuto;
  // Inlier threshold in pixels, for E on the normalized plane via the focal
  // lengths (t / f averaged over the two cameras), F and H in pixels.
  double max_error_px = 4.0;
  int min_num_inliers = 15;
  // E explains the F inliers when E_inliers / F_inliers >= this (COLMAP 0.95).
  double min_E_F_inlier_ratio = 0.95;
  // H explains the scene (planar or panoramic) when H_inliers / E_inliers
  // (or / F_inliers) > this (COLMAP 0.8).
  double max_H_inlier_ratio = 0.8;
  // A planar pose with |t| below this (plane-distance units) is panoramic.
  double max_panoramic_translation = 1e-2;
  // Watermark: a pure image-space translation explaining >= this ratio of
  // the inliers, all within `watermark_border_size` (fraction of the image
  // size) of the border.
  bool detect_watermark = true;
  double watermark_min_inlier_ratio = 0.7;
  double watermark_border_size = 0.1;
  // RANSAC of E, F and H (seeds derived from ransac.random_seed); its
  // max_error is set from max_error_px. E (or F) inliers below
  // ransac.min_inlier_ratio of the matches: no geometry.
  RansacOptions ransac;
  // COLMAP's multiple_models: after a geometry is found, its inliers are
  // removed and another one is sought among the remaining matches, until
  // none is found; two or more give config MULTIPLE (the first model's
  // matrices and pose, all models' inlier matches). Watermark models are
  // removed but not counted when multiple_ignore_watermark.
  bool multiple_models = false;
  bool multiple_ignore_watermark = true;
  // Ceres refinement of cam2_from_cam1 on the E inliers (Cauchy loss at the
  // threshold), then E = [t]_x R and the inliers re-selected.
  bool refine = true;

  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct TwoViewStats {
  size_t num_matches = 0;
  size_t num_E_inliers = 0, num_F_inliers = 0, num_H_inliers = 0;
  size_t num_trials = 0;  // Sum over the estimators run.
};

// Verifies the matches between keypoints1 (image 1, pixels) and keypoints2.
// camera1/camera2 may be null for the uncalibrated case (then only F and H,
// no pose; kFivePoint/kEightPoint need cameras and throw
// std::invalid_argument without them). Returns the geometry with image ids
// 0; config DEGENERATE (and no inliers) when too few matches or inliers,
// never throws on data. Deterministic for a given seed.
TwoViewGeometry EstimateTwoViewGeometry(const TwoViewGeometryOptions& options,
                                        const Camera* camera1, const std::vector<Eigen::Vector2d>& keypoints1,
                                        const Camera* camera2, const std::vector<Eigen::Vector2d>& keypoints2,
                                        const std::vector<FeatureMatch>& matches,
                                        TwoViewStats* stats = nullptr);

// Counts the correspondences (normalized rays) that triangulate (midpoint)
// in front of both cameras for cam2_from_cam1 (and marks them if in_front is
// not null).
size_t CountPointsInFront(const Rigid3d& cam2_from_cam1, const std::vector<Eigen::Vector3d>& rays1,
                          const std::vector<Eigen::Vector3d>& rays2, std::vector<char>* in_front = nullptr);

}  // namespace mvg
