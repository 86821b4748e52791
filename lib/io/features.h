// File formats of the two-view, PnP and triangulation tools (docs/twoview.md):
//
//   features/matches file: keypoints per image and matches per image pair
//   two-view geometries file: per pair config, E, F, H, cam2_from_cam1, inliers
//   correspondences file: 2D-3D correspondences per image
//   poses file: per image cam_from_world, status and inliers (mvg-pnp output)
//
// Each has a text form (first line a '#' comment saying who wrote it, one
// record a line, doubles with 17 significant digits so values read back
// bit-identical) and, except poses, a little-endian binary form starting with
// an 8-byte magic. Readers detect the form from the magic; writers choose it
// from the file extension (".bin" binary, anything else text). Pixels follow
// COLMAP's convention: the image's top-left corner is (0, 0), the centre of
// the first pixel is (0.5, 0.5). Readers return false with
// "FILE:LINE: what" (text) or "FILE: byte N: what" (binary).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"
#include "lib/scene/reconstruction.h"
#include "lib/twoview/types.h"

namespace mvg {

struct Keypoint {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // Pixels.
  double scale = 0;        // Pixels; only meaningful when has_shape.
  double orientation = 0;  // Radians, counter-clockwise from +x; when has_shape.
};

struct ImageKeypoints {
  image_t image_id = kInvalidImageId;
  camera_t camera_id = kInvalidCameraId;
  std::string name;  // No whitespace.
  bool has_shape = false;
  uint32_t descriptor_dim = 0;
  std::vector<Keypoint> keypoints;
  std::vector<uint8_t> descriptors;  // keypoints.size() x descriptor_dim, row-major.
};

// Keypoints of every image and the matches of every pair (ids into
// `images`). A keypoints-only file has no pairs.
struct FeatureMatches {
  std::map<image_t, ImageKeypoints> images;
  std::vector<ImagePairMatches> pairs;
  // Empty if consistent, else the first problem: pairs naming unknown or
  // equal images, duplicate pairs, match indices out of range, descriptor
  // sizes that disagree with the keypoint counts, names with whitespace.
  std::string Validate() const;
};

bool ReadFeatureMatches(const std::string& path, FeatureMatches* features, std::string* error);
bool WriteFeatureMatches(const FeatureMatches& features, const std::string& path,
                         std::string* error, const std::string& comment = "");

bool ReadTwoViewGeometries(const std::string& path, std::vector<TwoViewGeometry>* geometries,
                           std::string* error);
bool WriteTwoViewGeometries(const std::vector<TwoViewGeometry>& geometries,
                            const std::string& path, std::string* error,
                            const std::string& comment = "");

struct Correspondence2D3D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // Pixels.
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();  // World.
  int64_t point3D_id = -1;  // -1 if unknown.
};

struct ImageCorrespondences {
  image_t image_id = kInvalidImageId;
  camera_t camera_id = kInvalidCameraId;
  std::string name;
  std::vector<Correspondence2D3D> correspondences;
};

bool ReadCorrespondences(const std::string& path, std::vector<ImageCorrespondences>* images,
                         std::string* error);
bool WriteCorrespondences(const std::vector<ImageCorrespondences>& images,
                          const std::string& path, std::string* error,
                          const std::string& comment = "");

// One registered (or failed) image of mvg-pnp.
struct ImagePose {
  image_t image_id = kInvalidImageId;
  camera_t camera_id = kInvalidCameraId;
  std::string name;
  bool success = false;  // "ok" / "no_solution"
  uint32_t num_correspondences = 0;
  Rigid3d cam_from_world;  // Identity when !success.
  Camera camera;           // The camera used (refined when asked).
  std::vector<uint32_t> inliers;  // Indices into the image's correspondences.
};

bool ReadPoses(const std::string& path, std::vector<ImagePose>* poses, std::string* error);
bool WritePoses(const std::vector<ImagePose>& poses, const std::string& path, std::string* error,
                const std::string& comment = "");

}  // namespace mvg
