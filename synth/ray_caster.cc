#include "synth/ray_caster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace mvg::synth {

RayCaster::RayCaster(const Scene& scene) {
  for (const Mesh& mesh : scene.meshes) {
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      const Eigen::Vector3d a = mesh.positions_in_world[mesh.indices[t]].cast<double>();
      const Eigen::Vector3d b = mesh.positions_in_world[mesh.indices[t + 1]].cast<double>();
      const Eigen::Vector3d c = mesh.positions_in_world[mesh.indices[t + 2]].cast<double>();
      triangles_.push_back({a, b - a, c - a});
    }
  }
  if (triangles_.empty()) return;
  std::vector<Eigen::Vector3d> centroids(triangles_.size());
  for (size_t k = 0; k < triangles_.size(); ++k) {
    centroids[k] = triangles_[k].a + (triangles_[k].ab + triangles_[k].ac) / 3;
  }
  nodes_.reserve(2 * triangles_.size() / 4 + 1);
  Build(0, static_cast<uint32_t>(triangles_.size()), centroids);
}

uint32_t RayCaster::Build(uint32_t begin, uint32_t end, std::vector<Eigen::Vector3d>& centroids) {
  const uint32_t index = static_cast<uint32_t>(nodes_.size());
  nodes_.emplace_back();
  Eigen::AlignedBox3d box, centroid_box;
  for (uint32_t k = begin; k < end; ++k) {
    const Triangle& t = triangles_[k];
    box.extend(t.a);
    box.extend(t.a + t.ab);
    box.extend(t.a + t.ac);
    centroid_box.extend(centroids[k]);
  }
  nodes_[index].box = box;
  if (end - begin <= 4) {
    nodes_[index].first = begin;
    nodes_[index].count = end - begin;
    return index;
  }
  int axis = 0;
  centroid_box.diagonal().maxCoeff(&axis);
  const uint32_t middle = begin + (end - begin) / 2;
  // Sort triangles and centroids together by the centroid's coordinate.
  std::vector<uint32_t> order(end - begin);
  std::iota(order.begin(), order.end(), begin);
  std::nth_element(order.begin(), order.begin() + (middle - begin), order.end(), [&](uint32_t i, uint32_t j) {
    return centroids[i][axis] < centroids[j][axis] || (centroids[i][axis] == centroids[j][axis] && i < j);
  });
  std::vector<Triangle> triangles(end - begin);
  std::vector<Eigen::Vector3d> sorted(end - begin);
  for (uint32_t k = 0; k < order.size(); ++k) {
    triangles[k] = triangles_[order[k]];
    sorted[k] = centroids[order[k]];
  }
  std::copy(triangles.begin(), triangles.end(), triangles_.begin() + begin);
  std::copy(sorted.begin(), sorted.end(), centroids.begin() + begin);
  Build(begin, middle, centroids);
  const uint32_t second = Build(middle, end, centroids);
  nodes_[index].first = second;
  return index;
}

bool RayCaster::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double* s,
                          double min_s) const {
  if (nodes_.empty()) return false;
  const Eigen::Vector3d inverse = direction.cwiseInverse();
  double best = std::numeric_limits<double>::infinity();
  // Slab test: the entry parameter of the ray into box, or +inf when missed.
  const auto enter = [&](const Eigen::AlignedBox3d& box) {
    double lo = min_s, hi = best;
    for (int a = 0; a < 3; ++a) {
      double t0 = (box.min()[a] - origin[a]) * inverse[a], t1 = (box.max()[a] - origin[a]) * inverse[a];
      if (t0 > t1) std::swap(t0, t1);
      if (std::isnan(t0) || std::isnan(t1)) {  // Parallel to the slab and on its boundary plane.
        if (origin[a] < box.min()[a] || origin[a] > box.max()[a]) return std::numeric_limits<double>::infinity();
        continue;
      }
      lo = std::max(lo, t0);
      hi = std::min(hi, t1);
      if (lo > hi) return std::numeric_limits<double>::infinity();
    }
    return lo;
  };
  uint32_t stack[64];
  int top = 0;
  if (enter(nodes_[0].box) < best) stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (enter(node.box) >= best) continue;
    if (node.count > 0) {
      for (uint32_t k = node.first; k < node.first + node.count; ++k) {
        const Triangle& t = triangles_[k];
        const Eigen::Vector3d p = direction.cross(t.ac);
        const double det = t.ab.dot(p);
        if (det == 0) continue;
        const double inv_det = 1 / det;
        const Eigen::Vector3d o = origin - t.a;
        const double u = o.dot(p) * inv_det;
        if (u < 0 || u > 1) continue;
        const Eigen::Vector3d q = o.cross(t.ab);
        const double v = direction.dot(q) * inv_det;
        if (v < 0 || u + v > 1) continue;
        const double hit = t.ac.dot(q) * inv_det;
        if (hit > min_s && hit < best) best = hit;
      }
      continue;
    }
    // Nearer child last so that it is popped first.
    const uint32_t first = static_cast<uint32_t>(&node - nodes_.data()) + 1, second = node.first;
    const double t_first = enter(nodes_[first].box), t_second = enter(nodes_[second].box);
    if (t_first <= t_second) {
      if (t_second < best && top < 64) stack[top++] = second;
      if (t_first < best && top < 64) stack[top++] = first;
    } else {
      if (t_first < best && top < 64) stack[top++] = first;
      if (t_second < best && top < 64) stack[top++] = second;
    }
  }
  if (!(best < std::numeric_limits<double>::infinity())) return false;
  *s = best;
  return true;
}

}  // namespace mvg::synth
