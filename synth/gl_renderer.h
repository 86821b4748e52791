// Off-screen rasterization of a Scene through an ideal pinhole on the CPU:
// OSMesa with llvmpipe, an OpenGL 4.5 core context, no display and no GPU.
//
// Exactness: the projection matrix is built from the pinhole intrinsics so that
// a camera-frame point (u, v, w) lands at the window position of COLMAP's
// pixel (x, y) = (fx u / w + cx, fy v / w + cy): top-left image corner (0, 0),
// first pixel centre (0.5, 0.5). GL's window origin is bottom-left, so the
// projection flips y, and the rows read back bottom-up are flipped again; the
// buffers returned here are top row first. Rasterization samples at pixel
// centres, exactly where COLMAP puts them.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lib/geometry/rigid3d.h"
#include "synth/scene.h"

namespace mvg::synth {

struct PinholeView {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // COLMAP pixel convention.
  Rigid3d cam_from_world;
  double near_z = 0.01;  // Clip planes on the camera's z axis, metres.
  double far_z = 1000;
};

// Row-major, top row first. rgb: 3 bytes a pixel. depth: the camera-frame z
// (metres) of the surface seen at each pixel centre, 0 where there is none.
// triangle: 1 + the index (into GlRenderer::Triangles()) of the triangle seen
// at each pixel centre, 0 where there is none.
struct RenderBuffers {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;
  std::vector<float> depth;
  std::vector<uint32_t> triangle;
};

// A triangle of the uploaded scene in world, with its plane normal . X = d.
struct WorldTriangle {
  Eigen::Vector3d a, b, c;
  Eigen::Vector3d normal;  // (b - a) x (c - a), not normalized.
  double d = 0;
};

struct RenderSettings {
  bool lighting = false;  // Unlit base colour by default; else a headlight.
  bool triangle_ids = true;  // Also draw and read back the triangle-id buffer.
};

class GlRenderer {
 public:
  // Creates the OSMesa context (4.5 core). Sets LP_NUM_THREADS to
  // `raster_threads` unless the environment already sets it (0: leave
  // llvmpipe's default). Returns nullptr with `error` on failure.
  static std::unique_ptr<GlRenderer> Create(int raster_threads, std::string* error);
  ~GlRenderer();
  GlRenderer(const GlRenderer&) = delete;
  GlRenderer& operator=(const GlRenderer&) = delete;

  // Uploads meshes and textures (replacing any previous scene). The scene must
  // pass Scene::Validate(). False with `error` on GL failure.
  bool Upload(const Scene& scene, std::string* error);
  // Renders one view into `out`. False with `error` for sizes beyond the GL
  // limit or GL failure.
  bool Render(const PinholeView& view, const RenderSettings& settings, RenderBuffers* out,
              std::string* error);
  int MaxRenderSize() const { return max_size_; }
  // Every triangle of the uploaded scene, in draw order (mesh by mesh).
  const std::vector<WorldTriangle>& Triangles() const;
  // The uploaded scene's background colour, RGB in [0, 1].
  Eigen::Vector3f Background() const;
  std::string RendererName() const;

 private:
  GlRenderer() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int max_size_ = 0;
};

// The column-major 4x4 GL clip_from_cam matrix for a pinhole view, with the y
// flip described above and reversed depth in [0, 1]. Exposed for tests.
void PinholeClipFromCam(const PinholeView& view, double clip_from_cam[16]);

}  // namespace mvg::synth
