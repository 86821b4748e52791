// BAL ("Bundle Adjustment in the Large", Agarwal et al. 2010) problems.
//
// BAL: P = R X + t (R from angle-axis), p = -P.xy / P.z (the camera looks
// down -z, y up), r = 1 + k1 |p|^2 + k2 |p|^4, (u, v) = f r p, origin at the
// image centre. In COLMAP's frame (z forward, y down) this is
//   cam_from_world = diag(1, -1, -1) [R | t],
//   pixel = (u + cx, cy - v),
// a RADIAL camera (f, cx, cy, k1, k2). BAL has no image size: each camera's
// size is the smallest even one centred on the principal point that contains
// all its observations (plus a margin), and cx, cy are its centre.
#pragma once

#include <string>

#include "lib/scene/reconstruction.h"

namespace mvg {

// One image and one RADIAL camera per BAL camera (ids 1..N, names
// bal_00000...), one point3D per BAL point (ids 1..M). Errors as
// "FILE:LINE: what". Point errors are the reprojection errors.
bool ReadBal(const std::string& path, Reconstruction* reconstruction, std::string* error);

// Writes the reconstruction as BAL. Cameras must be SIMPLE_PINHOLE,
// SIMPLE_RADIAL, RADIAL, or PINHOLE with fx == fy; anything else is an error.
// Only observations of points3D are written; 17 significant digits.
bool WriteBal(const Reconstruction& reconstruction, const std::string& path, std::string* error,
              const std::string& comment = "");

}  // namespace mvg
