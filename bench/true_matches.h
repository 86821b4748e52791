// The true matches and two-view geometries of a COLMAP model with tracks:
// every pair of observations of one point3D in two images, and per pair the
// relative pose of the truth with all its matches as inliers. Used by
// bench/matches_gen (the memory figures) and fuzz/fuzz_seeds (seed files).
#pragma once

#include <algorithm>
#include <cstddef>
#include <map>
#include <utility>
#include <vector>

#include "lib/scene/features.h"
#include "lib/scene/reconstruction.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {

// Appends the pairs to features->pairs (at most max_per_pair matches each)
// and their geometries to *geometries, in image-id order.
inline void AddTrueMatches(const Reconstruction& model, size_t max_per_pair, FeatureMatches* features,
                           std::vector<TwoViewGeometry>* geometries) {
  std::map<std::pair<image_t, image_t>, std::vector<FeatureMatch>> pairs;
  for (const auto& [point3D_id, point3D] : model.points3D) {
    for (size_t a = 0; a < point3D.track.size(); ++a) {
      for (size_t b = a + 1; b < point3D.track.size(); ++b) {
        TrackElement e1 = point3D.track[a], e2 = point3D.track[b];
        if (e1.image_id == e2.image_id) continue;
        if (e1.image_id > e2.image_id) std::swap(e1, e2);
        auto& matches = pairs[{e1.image_id, e2.image_id}];
        if (matches.size() < max_per_pair) matches.push_back({e1.point2D_idx, e2.point2D_idx});
      }
    }
  }
  for (const auto& [ids, matches] : pairs) {
    features->pairs.push_back({ids.first, ids.second, matches});
    TwoViewGeometry& geometry = geometries->emplace_back();
    geometry.image_id1 = ids.first;
    geometry.image_id2 = ids.second;
    geometry.config = TwoViewConfig::kCalibrated;
    geometry.cam2_from_cam1 =
        model.images.at(ids.second).cam_from_world * model.images.at(ids.first).cam_from_world.Inverse();
    geometry.E = Eigen::Matrix3d::Identity();
    geometry.F = Eigen::Matrix3d::Identity();
    geometry.H = Eigen::Matrix3d::Identity();
    geometry.inlier_matches = matches;
    geometry.num_in_front = static_cast<uint32_t>(matches.size());
  }
}

}  // namespace mvg
