#include "synth/scene.h"

#include <algorithm>
#include <cmath>

namespace mvg::synth {

std::vector<Eigen::Vector3d> PlacedTarget::CornersInWorld() const {
  const Rigid3d world_from_target = target_from_world.Inverse();
  std::vector<Eigen::Vector3d> corners = board.CornerPoints();
  for (Eigen::Vector3d& corner : corners) corner = world_from_target * corner;
  return corners;
}

size_t Scene::NumTriangles() const {
  size_t n = 0;
  for (const Mesh& mesh : meshes) n += mesh.NumTriangles();
  return n;
}

size_t Scene::NumVertices() const {
  size_t n = 0;
  for (const Mesh& mesh : meshes) n += mesh.positions_in_world.size();
  return n;
}

Eigen::AlignedBox3d Scene::Bounds() const {
  Eigen::AlignedBox3d box;
  for (const Mesh& mesh : meshes) {
    for (uint32_t index : mesh.indices) {
      if (index < mesh.positions_in_world.size()) {
        box.extend(mesh.positions_in_world[index].cast<double>());
      }
    }
  }
  return box;
}

ViewHint Scene::Hint() const { return view_hint ? *view_hint : DefaultViewHint(); }

ViewHint Scene::DefaultViewHint() const {
  const Eigen::AlignedBox3d box = Bounds();
  ViewHint hint;
  if (box.isEmpty()) return hint;
  const double r = std::max(0.5 * box.diagonal().norm(), 1e-6);
  const Eigen::Vector3d up = up_in_world.normalized();
  hint.center = box.center();
  hint.orbit_radius = 2.5 * r;
  Eigen::Vector3d d = Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ().dot(up) * up;
  if (d.norm() < 1e-6) d = Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(up) * up;
  d = (d.normalized() * std::cos(0.26) + up * std::sin(0.26)).normalized();
  hint.walk_start = hint.center + 4 * r * d;
  hint.walk_end = hint.center + 1.8 * r * d;
  hint.shell_min = 2 * r;
  hint.shell_max = 3.5 * r;
  hint.min_depth = 0.3 * r;
  return hint;
}

std::string Scene::Validate() const {
  if (NumTriangles() == 0) return "scene '" + name + "' has no triangles";
  for (size_t m = 0; m < meshes.size(); ++m) {
    const Mesh& mesh = meshes[m];
    const std::string where = "mesh " + std::to_string(m) + ": ";
    if (mesh.indices.size() % 3 != 0) return where + "index count is not a multiple of 3";
    const size_t n = mesh.positions_in_world.size();
    if (!mesh.uvs.empty() && mesh.uvs.size() != n) return where + "uv count differs from position count";
    if (!mesh.colors.empty() && mesh.colors.size() != n) return where + "colour count differs from position count";
    for (uint32_t index : mesh.indices) {
      if (index >= n) return where + "index " + std::to_string(index) + " out of range (" + std::to_string(n) + " vertices)";
    }
    for (const Eigen::Vector3f& p : mesh.positions_in_world) {
      if (!p.allFinite()) return where + "non-finite vertex position";
    }
    if (mesh.material >= static_cast<int>(materials.size())) {
      return where + "material " + std::to_string(mesh.material) + " does not exist";
    }
    if (mesh.material >= 0) {
      const int texture = materials[mesh.material].texture;
      if (texture >= static_cast<int>(textures.size())) {
        return where + "texture " + std::to_string(texture) + " does not exist";
      }
      if (texture >= 0 && mesh.uvs.empty()) return where + "textured material but no texture coordinates";
    }
  }
  for (const Texture& texture : textures) {
    if (texture.width <= 0 || texture.height <= 0 ||
        texture.rgba.size() != static_cast<size_t>(texture.width) * texture.height * 4) {
      return "texture '" + texture.name + "' has no or inconsistent pixel data";
    }
  }
  return "";
}

}  // namespace mvg::synth
