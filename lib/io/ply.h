// PLY point clouds (ASCII, "format ascii 1.0"): one vertex per point3D with
// x y z (double) and red green blue (uchar); optionally camera centres as
// extra vertices coloured red. See docs/formats.md.
#pragma once

#include <string>

#include "lib/scene/reconstruction.h"

namespace mvg {

struct PlyOptions {
  bool with_cameras = false;
  std::string comment;
};

bool WritePly(const Reconstruction& reconstruction, const std::string& path, std::string* error,
              const PlyOptions& options = {});

// Reads the vertices (x, y, z and, if present, colour) of an ASCII PLY file as
// written by WritePly. Errors as "FILE:LINE: what".
bool ReadPlyPoints(const std::string& path, std::vector<Eigen::Vector3d>* points,
                   std::vector<std::array<uint8_t, 3>>* colors, std::string* error);

}  // namespace mvg
