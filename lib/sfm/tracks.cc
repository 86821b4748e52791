#include "lib/sfm/tracks.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace mvg {
namespace {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n), size_(n, 1) { std::iota(parent_.begin(), parent_.end(), size_t{0}); }
  size_t Find(size_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  // Returns the new root.
  size_t Union(size_t a, size_t b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return a;
    if (size_[a] < size_[b]) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
    return a;
  }

 private:
  std::vector<size_t> parent_;
  std::vector<size_t> size_;
};

bool ElementLess(const TrackElement& a, const TrackElement& b) {
  return a.image_id != b.image_id ? a.image_id < b.image_id : a.point2D_idx < b.point2D_idx;
}

}  // namespace

std::vector<std::vector<TrackElement>> BuildTracks(const TrackBuildOptions& options,
                                                   const std::vector<ImagePairMatches>& pairs,
                                                   TrackBuildStats* stats,
                                                   const std::vector<std::vector<double>>* match_costs) {
  if (match_costs != nullptr) {
    if (match_costs->size() != pairs.size()) throw std::invalid_argument("BuildTracks: match_costs per pair mismatch");
    for (size_t p = 0; p < pairs.size(); ++p) {
      if ((*match_costs)[p].size() != pairs[p].matches.size()) {
        throw std::invalid_argument("BuildTracks: pair " + std::to_string(p) + " has " +
                                    std::to_string(pairs[p].matches.size()) + " matches but " +
                                    std::to_string((*match_costs)[p].size()) + " costs");
      }
    }
  }
  TrackBuildStats local;
  TrackBuildStats& st = stats != nullptr ? *stats : local;
  st = TrackBuildStats();
  std::unordered_map<uint64_t, size_t> node_of;
  std::vector<TrackElement> nodes;
  std::vector<std::pair<size_t, size_t>> edges;
  std::vector<double> edge_costs;
  auto node = [&](uint32_t image_id, uint32_t idx) {
    const uint64_t key = (static_cast<uint64_t>(image_id) << 32) | idx;
    const auto [it, inserted] = node_of.emplace(key, nodes.size());
    if (inserted) nodes.push_back({image_id, idx});
    return it->second;
  };
  for (size_t p = 0; p < pairs.size(); ++p) {
    const ImagePairMatches& pair = pairs[p];
    if (pair.image_id1 == pair.image_id2) continue;
    for (size_t k = 0; k < pair.matches.size(); ++k) {
      const FeatureMatch& m = pair.matches[k];
      edges.emplace_back(node(pair.image_id1, m.point2D_idx1), node(pair.image_id2, m.point2D_idx2));
      edge_costs.push_back(match_costs != nullptr ? (*match_costs)[p][k] : 0.0);
    }
  }
  st.num_observations = nodes.size();
  UnionFind components(nodes.size());
  for (const auto& [a, b] : edges) components.Union(a, b);

  // Members of each component, and whether it has a conflict.
  std::unordered_map<size_t, std::vector<size_t>> members;
  for (size_t i = 0; i < nodes.size(); ++i) members[components.Find(i)].push_back(i);
  st.num_components = members.size();
  std::vector<char> conflicting_root(nodes.size(), 0);
  for (auto& [root, list] : members) {
    std::vector<image_t> images;
    for (size_t i : list) images.push_back(nodes[i].image_id);
    std::sort(images.begin(), images.end());
    if (std::adjacent_find(images.begin(), images.end()) != images.end()) {
      conflicting_root[root] = 1;
      ++st.num_conflicting_components;
    }
  }

  std::vector<std::vector<TrackElement>> tracks;
  auto emit = [&](const std::vector<size_t>& list) {
    if (list.size() < options.min_track_length) return;
    std::vector<TrackElement> track;
    for (size_t i : list) track.push_back(nodes[i]);
    std::sort(track.begin(), track.end(), ElementLess);
    tracks.push_back(std::move(track));
  };
  for (auto& [root, list] : members) {
    if (!conflicting_root[root]) emit(list);
  }
  if (options.split_conflicts && st.num_conflicting_components > 0) {
    // Conflict-free union over the edges of conflicting components, in input
    // order. Each partial track keeps its sorted image list.
    UnionFind split(nodes.size());
    std::vector<std::vector<image_t>> images_of(nodes.size());
    for (size_t i = 0; i < nodes.size(); ++i) {
      if (conflicting_root[components.Find(i)]) images_of[i] = {nodes[i].image_id};
    }
    // Edge priority within conflicting components: first the number of
    // triangles the match closes (a third keypoint matched to both ends: true
    // matches of a long track close many, chance matches almost none), then
    // the cost, then input order.
    std::vector<std::vector<size_t>> neighbors(nodes.size());
    for (const auto& [a, b] : edges) {
      if (!conflicting_root[components.Find(a)]) continue;
      neighbors[a].push_back(b);
      neighbors[b].push_back(a);
    }
    for (auto& list : neighbors) {
      std::sort(list.begin(), list.end());
      list.erase(std::unique(list.begin(), list.end()), list.end());
    }
    std::vector<size_t> triangles(edges.size(), 0);
    for (size_t e = 0; e < edges.size(); ++e) {
      const auto [a, b] = edges[e];
      if (!conflicting_root[components.Find(a)]) continue;
      const auto& na = neighbors[a];
      const auto& nb = neighbors[b];
      size_t i = 0, j = 0;
      while (i < na.size() && j < nb.size()) {
        if (na[i] < nb[j]) {
          ++i;
        } else if (nb[j] < na[i]) {
          ++j;
        } else {
          ++triangles[e];
          ++i;
          ++j;
        }
      }
    }
    std::vector<size_t> order(edges.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) {
      if (triangles[x] != triangles[y]) return triangles[x] > triangles[y];
      return edge_costs[x] < edge_costs[y];
    });
    for (size_t e : order) {
      const auto [a, b] = edges[e];
      if (!conflicting_root[components.Find(a)]) continue;
      const size_t ra = split.Find(a), rb = split.Find(b);
      if (ra == rb) continue;
      const auto& ia = images_of[ra];
      const auto& ib = images_of[rb];
      std::vector<image_t> merged;
      merged.reserve(ia.size() + ib.size());
      std::merge(ia.begin(), ia.end(), ib.begin(), ib.end(), std::back_inserter(merged));
      if (std::adjacent_find(merged.begin(), merged.end()) != merged.end()) {
        ++st.num_rejected_matches;
        continue;
      }
      const size_t root = split.Union(ra, rb);
      images_of[ra].clear();
      images_of[rb].clear();
      images_of[root] = std::move(merged);
    }
    std::unordered_map<size_t, std::vector<size_t>> parts;
    for (size_t i = 0; i < nodes.size(); ++i) {
      if (conflicting_root[components.Find(i)]) parts[split.Find(i)].push_back(i);
    }
    for (auto& [root, list] : parts) emit(list);
  }
  std::sort(tracks.begin(), tracks.end(),
            [](const auto& a, const auto& b) { return ElementLess(a.front(), b.front()); });
  st.num_tracks = tracks.size();
  return tracks;
}

}  // namespace mvg
