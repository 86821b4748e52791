#include "lib/features/verification_filter.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace mvg {
namespace {

bool HasPose(TwoViewConfig config) {
  return config == TwoViewConfig::kCalibrated || config == TwoViewConfig::kPlanar ||
         config == TwoViewConfig::kPanoramic;
}

void Reject(TwoViewGeometry* geometry) {
  geometry->config = TwoViewConfig::kDegenerate;
  geometry->E.setZero();
  geometry->F.setZero();
  geometry->H.setZero();
  geometry->cam2_from_cam1 = Rigid3d();
  geometry->inlier_matches.clear();
  geometry->num_in_front = 0;
}

double AngleDeg(const Eigen::Matrix3d& rotation) {
  const double cos_angle = std::clamp((rotation.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(cos_angle) * 180.0 / 3.14159265358979323846;
}

}  // namespace

void PairConsistencyOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("PairConsistencyOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (!(min_inlier_ratio >= 0 && min_inlier_ratio <= 1)) fail("min_inlier_ratio must be in [0, 1]", min_inlier_ratio);
  if (!(max_cycle_error_deg > 0) || !std::isfinite(max_cycle_error_deg)) {
    fail("max_cycle_error_deg must be > 0", max_cycle_error_deg);
  }
}

PairConsistencyStats RejectInconsistentPairs(const PairConsistencyOptions& options, const FeatureMatches& features,
                                             const std::map<camera_t, Camera>& cameras,
                                             std::vector<TwoViewGeometry>* geometries) {
  options.Check();
  if (geometries->size() != features.pairs.size()) {
    throw std::invalid_argument("RejectInconsistentPairs: " + std::to_string(geometries->size()) +
                                " geometries for " + std::to_string(features.pairs.size()) + " pairs");
  }
  PairConsistencyStats stats;
  auto calibrated = [&](image_t id) {
    const auto it = features.images.find(id);
    return it != features.images.end() && cameras.count(it->second.camera_id) > 0;
  };
  for (size_t p = 0; p < geometries->size(); ++p) {
    TwoViewGeometry& g = (*geometries)[p];
    if (g.inlier_matches.empty()) continue;
    if (options.reject_uncalibrated && calibrated(g.image_id1) && calibrated(g.image_id2) &&
        (g.config == TwoViewConfig::kUncalibrated || g.config == TwoViewConfig::kPlanarOrPanoramic)) {
      Reject(&g);
      ++stats.num_rejected_uncalibrated;
      continue;
    }
    if (static_cast<double>(g.inlier_matches.size()) < options.min_inlier_ratio * features.pairs[p].matches.size()) {
      Reject(&g);
      ++stats.num_rejected_ratio;
    }
  }

  // Edges: pairs with a pose between calibrated images, keyed (small, large)
  // id with the rotation cam_large_from_cam_small.
  std::map<std::pair<image_t, image_t>, size_t> edge_of;
  std::vector<size_t> edge_geometry;
  std::vector<Eigen::Matrix3d> edge_rotation;
  std::map<image_t, std::vector<image_t>> neighbours;
  for (size_t p = 0; p < geometries->size(); ++p) {
    const TwoViewGeometry& g = (*geometries)[p];
    if (g.inlier_matches.empty() || !HasPose(g.config) || !calibrated(g.image_id1) || !calibrated(g.image_id2)) continue;
    Eigen::Matrix3d rotation = g.cam2_from_cam1.rotation.toRotationMatrix();
    image_t a = g.image_id1, b = g.image_id2;
    if (a > b) {
      std::swap(a, b);
      rotation.transposeInPlace();
    }
    if (!edge_of.emplace(std::make_pair(a, b), edge_geometry.size()).second) continue;
    edge_geometry.push_back(p);
    edge_rotation.push_back(rotation);
    neighbours[a].push_back(b);
    neighbours[b].push_back(a);
  }
  for (auto& [id, list] : neighbours) std::sort(list.begin(), list.end());

  // Triplets i < j < k with all three edges; a triplet is bad when
  // R_ik^T R_jk R_ij is far from the identity.
  struct Triplet {
    size_t edges[3];
    bool bad;
    bool alive = true;
  };
  std::vector<Triplet> triplets;
  std::vector<std::vector<size_t>> triplets_of_edge(edge_geometry.size());
  for (const auto& [ij, e_ij] : edge_of) {
    const image_t i = ij.first, j = ij.second;
    const std::vector<image_t>& ni = neighbours[i];
    const std::vector<image_t>& nj = neighbours[j];
    for (image_t k : ni) {
      if (k <= j || !std::binary_search(nj.begin(), nj.end(), k)) continue;
      const size_t e_ik = edge_of.at({i, k}), e_jk = edge_of.at({j, k});
      const Eigen::Matrix3d cycle = edge_rotation[e_ik].transpose() * edge_rotation[e_jk] * edge_rotation[e_ij];
      Triplet t{{e_ij, e_ik, e_jk}, AngleDeg(cycle) > options.max_cycle_error_deg};
      for (size_t e : t.edges) triplets_of_edge[e].push_back(triplets.size());
      stats.num_bad_triplets += t.bad;
      triplets.push_back(t);
    }
  }
  stats.num_triplets = triplets.size();
  std::vector<long> good(edge_geometry.size(), 0), bad(edge_geometry.size(), 0);
  for (const Triplet& t : triplets) {
    for (size_t e : t.edges) (t.bad ? bad : good)[e] += 1;
  }
  std::vector<char> removed(edge_geometry.size(), 0);
  while (true) {
    // The edge with the largest excess of bad triplets (ties: the first).
    long worst_excess = 0;
    size_t worst = edge_geometry.size();
    for (size_t e = 0; e < edge_geometry.size(); ++e) {
      if (!removed[e] && bad[e] - good[e] > worst_excess) {
        worst_excess = bad[e] - good[e];
        worst = e;
      }
    }
    if (worst == edge_geometry.size()) break;
    removed[worst] = 1;
    Reject(&(*geometries)[edge_geometry[worst]]);
    ++stats.num_rejected_cycles;
    for (size_t t : triplets_of_edge[worst]) {
      if (!triplets[t].alive) continue;
      triplets[t].alive = false;
      for (size_t e : triplets[t].edges) (triplets[t].bad ? bad : good)[e] -= 1;
    }
  }
  return stats;
}

}  // namespace mvg
