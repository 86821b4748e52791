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
#include "lib/scene/correspondences.h"
#include "lib/scene/features.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {

bool ReadFeatureMatches(const std::string& path, FeatureMatches* features, std::string* error);
bool WriteFeatureMatches(const FeatureMatches& features, const std::string& path,
                         std::string* error, const std::string& comment = "");

bool ReadTwoViewGeometries(const std::string& path, std::vector<TwoViewGeometry>* geometries,
                           std::string* error);
bool WriteTwoViewGeometries(const std::vector<TwoViewGeometry>& geometries,
                            const std::string& path, std::string* error,
                            const std::string& comment = "");

bool ReadCorrespondences(const std::string& path, std::vector<ImageCorrespondences>* images,
                         std::string* error);
bool WriteCorrespondences(const std::vector<ImageCorrespondences>& images,
                          const std::string& path, std::string* error,
                          const std::string& comment = "");

bool ReadPoses(const std::string& path, std::vector<ImagePose>* poses, std::string* error);
bool WritePoses(const std::vector<ImagePose>& poses, const std::string& path, std::string* error,
                const std::string& comment = "");

}  // namespace mvg
