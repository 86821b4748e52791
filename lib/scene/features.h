// Features of the scene: keypoints (with optional shape and descriptors) per
// image, and the putative matches of image pairs, indexed into those
// keypoints. Extraction and matching (lib/features) produce them, lib/io reads
// and writes them, the estimators and lib/sfm consume them.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lib/scene/reconstruction.h"

namespace mvg {

// Indices into the keypoint lists of image 1 and image 2 of a pair.
struct FeatureMatch {
  uint32_t point2D_idx1 = 0;
  uint32_t point2D_idx2 = 0;
  bool operator==(const FeatureMatch& o) const {
    return point2D_idx1 == o.point2D_idx1 && point2D_idx2 == o.point2D_idx2;
  }
};

// The (putative) matches of one image pair.
struct ImagePairMatches {
  uint32_t image_id1 = 0xffffffffu;
  uint32_t image_id2 = 0xffffffffu;
  std::vector<FeatureMatch> matches;
};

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

}  // namespace mvg
