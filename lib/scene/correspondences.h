// 2D-3D correspondences of an image (the input of absolute pose) and the
// registered (or failed) state of an image that was posed from them.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"
#include "lib/scene/reconstruction.h"

namespace mvg {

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

}  // namespace mvg
