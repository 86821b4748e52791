// The verified geometry of an image pair (COLMAP's TwoViewGeometry): its
// configuration, E, F, H, the relative pose and the inlier matches. Written by
// lib/estimators, read and written by lib/io, used by lib/sfm.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lib/geometry/rigid3d.h"
#include "lib/scene/features.h"

namespace mvg {

// COLMAP's TwoViewGeometry::ConfigurationType, same ids and meaning:
// calibrated (E with enough points in front), uncalibrated (F only),
// planar (H explains the E/F inliers, with translation), panoramic (H, no
// translation: pure rotation), planar_or_panoramic (H, uncalibrated),
// watermark (a pure image-space translation near the border), degenerate
// (too few inliers for any model).
enum class TwoViewConfig : int {
  kUndefined = 0,
  kDegenerate = 1,
  kCalibrated = 2,
  kUncalibrated = 3,
  kPlanar = 4,
  kPanoramic = 5,
  kPlanarOrPanoramic = 6,
  kWatermark = 7,
  kMultiple = 8,
};

inline const char* TwoViewConfigName(TwoViewConfig config) {
  switch (config) {
    case TwoViewConfig::kUndefined: return "UNDEFINED";
    case TwoViewConfig::kDegenerate: return "DEGENERATE";
    case TwoViewConfig::kCalibrated: return "CALIBRATED";
    case TwoViewConfig::kUncalibrated: return "UNCALIBRATED";
    case TwoViewConfig::kPlanar: return "PLANAR";
    case TwoViewConfig::kPanoramic: return "PANORAMIC";
    case TwoViewConfig::kPlanarOrPanoramic: return "PLANAR_OR_PANORAMIC";
    case TwoViewConfig::kWatermark: return "WATERMARK";
    case TwoViewConfig::kMultiple: return "MULTIPLE";
  }
  return "UNDEFINED";
}

inline std::optional<TwoViewConfig> TwoViewConfigFromName(const std::string& name) {
  for (int id = 0; id <= 8; ++id) {
    const auto config = static_cast<TwoViewConfig>(id);
    if (name == TwoViewConfigName(config)) return config;
  }
  return std::nullopt;
}

// The verified geometry of images (1, 2). Matrices not estimated are zero.
// E: x2^T E x1 = 0 on normalized rays; F: on pixels; H: x2 ~ H x1 in pixels.
// cam2_from_cam1 has |t| = 1 (or t = 0 for panoramic) and is set for the
// calibrated, planar and panoramic configurations; identity otherwise.
struct TwoViewGeometry {
  uint32_t image_id1 = 0;
  uint32_t image_id2 = 0;
  TwoViewConfig config = TwoViewConfig::kUndefined;
  Eigen::Matrix3d E = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  Rigid3d cam2_from_cam1;
  std::vector<FeatureMatch> inlier_matches;
  // Inliers triangulated in front of both cameras for cam2_from_cam1.
  uint32_t num_in_front = 0;
};

}  // namespace mvg
