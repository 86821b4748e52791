// Renders a whole data set: images, depth maps, the gt/ sparse model with
// tracks, and (for chessboard scenes) the corner truth. Layout and formats in
// docs/render.md:
//   OUT/images/NAME          PNG, 8-bit RGB
//   OUT/depth/NAME.depth     float32 z in metres (depth_map.h)
//   OUT/gt/                  COLMAP text model (cameras, images with points2D,
//                            points3D with tracks), 17 significant digits
//   OUT/corners.txt          chessboard scenes only (ground_truth.h)
// Same inputs => byte-identical files, whatever `threads` is.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "lib/scene/reconstruction.h"
#include "synth/ground_truth.h"
#include "synth/scene.h"
#include "synth/view_renderer.h"

namespace mvg::synth {

struct ViewSpec {
  std::string name;  // Image file name, e.g. "000001.png".
  camera_t camera_id = kInvalidCameraId;
  Rigid3d cam_from_world;
};

struct DatasetOptions {
  ViewRenderOptions render;
  int raster_threads = 2;     // llvmpipe threads (LP_NUM_THREADS) unless set in the environment.
  double blur_sigma_px = 0;   // Gaussian blur of the final image.
  double noise_sigma = 0;     // Additive Gaussian noise, grey levels.
  uint64_t seed = 0;          // Noise and gt sampling.
  TrackOptions tracks;        // tracks.seed is overridden by seed.
  std::string comment;        // First line of the text files written.
  // Called after each view is rendered (done, total); may print progress.
  std::function<void(size_t, size_t)> progress;
};

struct DatasetSummary {
  size_t num_images = 0;
  size_t num_points3D = 0;
  size_t num_observations = 0;
  size_t num_corner_views = 0;
  double render_s = 0;   // Rasterization, readback and resampling.
  double write_s = 0;    // PNG and depth encoding and writing.
  double truth_s = 0;    // Tracks, corners, gt model.
  std::string renderer;  // GL_RENDERER and version.
  // The virtual pinhole of each camera (distorted cameras render through it).
  std::map<camera_t, PinholeView> virtual_views;
};

// False with `error` for an invalid scene or camera, an unknown camera id, a
// view that sees nothing of the scene (all depths 0), or I/O and GL failures.
// OUT must exist; its images/, depth/ and gt/ are created.
bool RenderDataset(const Scene& scene, const std::map<camera_t, Camera>& cameras,
                   const std::vector<ViewSpec>& views, const DatasetOptions& options,
                   const std::string& out_dir, DatasetSummary* summary, std::string* error);

// Clip planes for a view: far just beyond the farthest bounding-box corner,
// near = far * 1e-5 (reversed float depth keeps precision).
void ClipPlanes(const Eigen::AlignedBox3d& bounds, const Rigid3d& cam_from_world, double* near_z,
                double* far_z);

}  // namespace mvg::synth
