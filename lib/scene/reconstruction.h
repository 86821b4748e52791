// A sparse reconstruction in COLMAP's data model: cameras, images with their
// cam_from_world and 2D points, and points3D with tracks.
//
// Containers are std::map keyed by id so iteration (and every file written
// from it) is in id order, deterministic across runs and thread counts.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"

namespace mvg {

using image_t = uint32_t;
using point2D_t = uint32_t;
using point3D_t = uint64_t;
constexpr image_t kInvalidImageId = std::numeric_limits<image_t>::max();
constexpr point3D_t kInvalidPoint3DId = std::numeric_limits<point3D_t>::max();

struct Point2D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // Pixels, COLMAP convention.
  point3D_t point3D_id = kInvalidPoint3DId;
  bool HasPoint3D() const { return point3D_id != kInvalidPoint3DId; }
};

struct Image {
  image_t image_id = kInvalidImageId;
  std::string name;
  camera_t camera_id = kInvalidCameraId;
  // False for an image the mapper knows but has not posed yet: its
  // cam_from_world is meaningless, none of its points2D observes a point3D,
  // and model writers leave it out (COLMAP's sparse format holds registered
  // images only). Images read from a model file are registered.
  bool registered = true;
  Rigid3d cam_from_world;
  std::vector<Point2D> points2D;

  Eigen::Vector3d CenterInWorld() const { return cam_from_world.OriginOfBInA(); }
  size_t NumPoints3D() const;
};

struct TrackElement {
  image_t image_id = kInvalidImageId;
  point2D_t point2D_idx = 0;  // Zero-based index into Image::points2D.
  bool operator==(const TrackElement& o) const {
    return image_id == o.image_id && point2D_idx == o.point2D_idx;
  }
};

struct Point3D {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();  // In world.
  std::array<uint8_t, 3> color = {0, 0, 0};
  double error = -1;  // Mean reprojection error in pixels; -1 if unknown.
  std::vector<TrackElement> track;
};

// COLMAP model_analyzer's numbers.
struct ReconstructionStats {
  size_t num_cameras = 0;
  size_t num_images = 0;
  size_t num_registered_images = 0;
  size_t num_points3D = 0;
  size_t num_observations = 0;
  double mean_track_length = 0;
  double mean_observations_per_image = 0;
  double mean_reprojection_error_px = 0;  // Recomputed from the geometry.
  double median_reprojection_error_px = 0;
  double mean_stored_error_px = 0;  // Mean of Point3D::error where known.
  // Observations of points behind their camera, left out of the errors.
  size_t num_observations_behind_camera = 0;
};

class Reconstruction {
 public:
  std::map<camera_t, Camera> cameras;
  std::map<image_t, Image> images;
  std::map<point3D_t, Point3D> points3D;

  // Adds a point and links every track element's Point2D to it; the elements
  // must exist. Returns the new id (max existing id + 1).
  point3D_t AddPoint3D(const Eigen::Vector3d& xyz, std::vector<TrackElement> track,
                       std::array<uint8_t, 3> color = {0, 0, 0});
  // Removes a point and unlinks its observations.
  void DeletePoint3D(point3D_t point3D_id);

  // Every inconsistency, one message each (empty when consistent): images with
  // unknown cameras, unregistered images that observe points3D, invalid cameras, track entries that refer to missing
  // images or 2D points or to 2D points that point elsewhere, 2D points that
  // refer to missing points3D or are missing from that point's track,
  // duplicate track entries, non-finite values.
  std::vector<std::string> Problems() const;
  // The first of Problems(), empty when consistent: the Validate() of every
  // data type (Camera, FeatureMatches, synth::Scene).
  std::string Validate() const;

  // Reprojection error of one observation in pixels; +inf if behind camera.
  double ReprojectionErrorPx(const Point3D& point3D, const TrackElement& element) const;
  // Recomputes Point3D::error as the mean reprojection error of its track.
  void UpdatePointErrors();

  ReconstructionStats ComputeStats() const;

  size_t NumObservations() const;
  size_t NumRegisteredImages() const;
  // This reconstruction without its unregistered images (what a model file
  // holds): itself when every image is registered, else a copy of it without
  // them in *storage.
  const Reconstruction& RegisteredOnly(Reconstruction* storage) const;
};

// Equality of two reconstructions up to `tolerance` on every real number
// (0 for bit-exact); appends the first differences found to `differences`.
bool ReconstructionsEqual(const Reconstruction& a, const Reconstruction& b, double tolerance,
                          std::vector<std::string>* differences);

}  // namespace mvg
