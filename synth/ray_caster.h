// Nearest-hit ray casting against a Scene's triangles on the CPU, in double,
// through a bounding-volume hierarchy: what the trajectories use to keep
// cameras clear of the geometry and views overlapping, without rendering.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "synth/scene.h"

namespace mvg::synth {

class RayCaster {
 public:
  // Builds the hierarchy over every triangle of every mesh (median splits on
  // the longest axis of the centroids, leaves of at most 4 triangles).
  explicit RayCaster(const Scene& scene);

  // The smallest s > min_s with origin + s * direction on a triangle (both
  // faces count; direction need not be unit, so s is in its units), or false
  // when the ray meets nothing. Moeller-Trumbore in double; edges are closed.
  bool Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double* s,
                 double min_s = 0) const;

  size_t NumTriangles() const { return triangles_.size(); }

 private:
  struct Triangle {
    Eigen::Vector3d a, ab, ac;
  };
  struct Node {
    Eigen::AlignedBox3d box;
    uint32_t first = 0;  // Leaf: first triangle; inner: index of the second child (the first follows).
    uint32_t count = 0;  // Leaf: number of triangles; 0 for inner nodes.
  };
  uint32_t Build(uint32_t begin, uint32_t end, std::vector<Eigen::Vector3d>& centroids);

  std::vector<Triangle> triangles_;
  std::vector<Node> nodes_;
};

}  // namespace mvg::synth
