// A renderable scene: triangle meshes already flattened into the world frame,
// base-colour materials and RGBA8 textures. Everything the renderer draws and
// everything the ground truth is computed from lives here, in one frame
// ("world"), so the truth cannot disagree with the pixels.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lib/calib/target.h"
#include "lib/geometry/rigid3d.h"

namespace mvg::synth {

// Texture sampler settings with glTF's (= OpenGL's) enum values.
struct Sampler {
  static constexpr int kNearest = 9728, kLinear = 9729;
  static constexpr int kLinearMipmapLinear = 9987;
  static constexpr int kRepeat = 10497, kClampToEdge = 33071, kMirroredRepeat = 33648;
  int mag_filter = kLinear;
  int min_filter = kLinearMipmapLinear;  // Any *_MIPMAP_* filter builds mipmaps.
  int wrap_s = kRepeat;
  int wrap_t = kRepeat;
};

// RGBA8, rows top to bottom: texture coordinate (0, 0) is the top-left corner
// of the first row, as glTF defines it.
struct Texture {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;
  Sampler sampler;
  std::string name;  // For error messages.
};

// Unlit colour = base_color_factor * vertex colour * texture(uv).
struct Material {
  Eigen::Vector4f base_color_factor = Eigen::Vector4f::Ones();
  int texture = -1;  // Index into Scene::textures, -1 for none.
};

// One indexed triangle list. uvs and colors are empty or one per position.
struct Mesh {
  std::vector<Eigen::Vector3f> positions_in_world;
  std::vector<Eigen::Vector2f> uvs;
  std::vector<Eigen::Vector4f> colors;
  std::vector<uint32_t> indices;  // Three per triangle.
  int material = -1;              // Index into Scene::materials, -1: white.
  size_t NumTriangles() const { return indices.size() / 3; }
};

// A calibration target in the scene: the board type mvg-calibrate uses
// (lib/calib/target.h: chessboard, ChArUco board or ChArUco cube, corner ids
// and target-frame positions as there) and where it stands.
struct PlacedTarget {
  BoardSpec board;
  Rigid3d target_from_world;
  std::vector<Eigen::Vector3d> CornersInWorld() const;  // Indexed by corner id.
};

// Where the trajectories go, in world: orbits circle `center` at
// `orbit_radius` (in the plane orthogonal to up, raised by the elevation),
// walks go from walk_start to walk_end looking along the way, random views
// lie in the shell [shell_min, shell_max] around `center`. Builtin scenes set
// it; for files it comes from the bounds (DefaultViewHint).
struct ViewHint {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double orbit_radius = 1;
  Eigen::Vector3d walk_start = Eigen::Vector3d::Zero();
  Eigen::Vector3d walk_end = Eigen::Vector3d::Zero();
  double shell_min = 1, shell_max = 2;
  // Views keep most of their image farther than this from the camera (z in
  // metres; see PlacementOptions in trajectory.h).
  double min_depth = 0.1;
};

struct Scene {
  std::string name;
  std::vector<Mesh> meshes;
  std::vector<Material> materials;
  std::vector<Texture> textures;
  Eigen::Vector3f background = Eigen::Vector3f(0.5f, 0.5f, 0.5f);  // RGB in [0, 1].
  Eigen::Vector3d up_in_world = Eigen::Vector3d::UnitY();  // glTF is y-up; so are the builtins.
  std::optional<PlacedTarget> target;  // Board scenes only.
  std::optional<ViewHint> view_hint;
  // What the scene shows more than once on purpose (builtin:facade), empty
  // when no two surfaces share texture content.
  std::string repetition;

  // view_hint if set, else DefaultViewHint().
  ViewHint Hint() const;
  // From the bounds' centre c and radius r (half the diagonal): orbit at 2.5 r,
  // walk from c + 4 r d to c + 1.8 r d (d the horizontal direction of +z
  // rotated toward up by 15 degrees), shell [2 r, 3.5 r], min_depth 0.3 r.
  ViewHint DefaultViewHint() const;

  size_t NumTriangles() const;
  size_t NumVertices() const;
  // Axis-aligned bounds of all vertices (empty box when there are none).
  Eigen::AlignedBox3d Bounds() const;
  // Empty when drawable, else what is wrong (no triangles, index out of
  // range, bad material or texture reference, size mismatches, non-finite).
  std::string Validate() const;
};

}  // namespace mvg::synth
