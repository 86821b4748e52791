// Ground truth written beside the rendered images: the sparse model with
// tracks (gt/), and the chessboard corner truth (corners.txt).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "lib/scene/reconstruction.h"
#include "lib/io/depth_map.h"
#include "synth/scene.h"

namespace mvg::synth {

struct TrackOptions {
  int points_per_view = 500;          // Candidate surface points drawn in each view.
  double visibility_tolerance = 0.005;  // Relative depth agreement for "visible".
  int min_track_length = 2;           // Points seen in fewer views are dropped.
  uint64_t seed = 0;
};

// A candidate surface point: drawn at a random pixel centre of a view where
// the depth map holds a surface (exact there, see view_renderer.h),
// unprojected with that depth, coloured from that view's pixel.
struct SurfaceSample {
  Eigen::Vector3d point_in_world;
  std::array<uint8_t, 3> color;
};

// Draws the candidates of one view, deterministically from
// (options.seed, view_index). rgb: that view's image, top row first.
std::vector<SurfaceSample> SampleVisibleSurface(const ViewTruth& view, const std::vector<uint8_t>& rgb,
                                                size_t view_index, const TrackOptions& options);

// Adds the observation of every candidate in view `image_id` where
// PointVisible says it is seen: Point2D at ImgFromCam(cam_from_world * X).
// `observations[c]` collects (image_id, xy) for candidate c.
void ObserveSamples(const ViewTruth& view, image_t image_id, const std::vector<SurfaceSample>& samples,
                    const TrackOptions& options,
                    std::vector<std::vector<std::pair<image_t, Eigen::Vector2d>>>* observations);

// Turns candidates and their observations into points3D with tracks in
// `reconstruction` (whose images must exist), keeping those seen in at least
// min_track_length views, in candidate order (so ids are deterministic).
void AddTracks(const std::vector<SurfaceSample>& samples,
               const std::vector<std::vector<std::pair<image_t, Eigen::Vector2d>>>& observations,
               const TrackOptions& options, Reconstruction* reconstruction);

// Corner truth of a chessboard in one view.
struct CornerObservation {
  int corner_id = 0;  // j * cols + i for inner corner (i, j).
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // COLMAP pixel convention.
};
struct CornerView {
  image_t image_id = kInvalidImageId;
  std::string name;
  Rigid3d cam_from_target;
  std::vector<CornerObservation> corners;  // Only corners inside the image and in front.
};
struct CornerTruth {
  PlacedTarget target;
  std::vector<CornerView> views;
};

// The corners of `target` as seen by a camera at cam_from_world: every inner
// corner that is in front (of several boards: on a board seen from its front)
// and projects inside the image.
CornerView ProjectCorners(const PlacedTarget& target, const Camera& camera,
                          const Rigid3d& cam_from_world);

// corners.txt (see docs/render.md): text, 17 significant digits, atomic.
bool WriteCornerTruth(const std::string& path, const CornerTruth& truth, const std::string& comment,
                      std::string* error);
bool ReadCornerTruth(const std::string& path, CornerTruth* truth, std::string* error);

}  // namespace mvg::synth
