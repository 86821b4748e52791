// Uncalibrated camera resectioning: a 3 x 4 projection matrix from 3D-2D
// correspondences, and its decomposition into K [R | t].
#pragma once

#include <Eigen/Core>
#include <vector>

#include "lib/geometry/rigid3d.h"

namespace mvg {

// Normalized DLT: x_i ~ P [X_i; 1], 12 unknowns, two equations per point from
// [x_i]_x P X_i = 0, with Hartley normalization of the 2D points (mean
// distance sqrt(2)) and 3D points (mean distance sqrt(3)); P is the
// least-squares null vector, de-normalized and scaled to ||P||_F = 1 with
// det(P_3x3) > 0 (the sign of P is otherwise free: the depth of a point,
// sign(det P_3x3) (P X)_3, does not depend on it).
// points2D_px may be pixels (COLMAP convention) or any 2D frame; P maps
// into that frame.
// Reference: Hartley & Zisserman, 2nd ed., algorithm 7.1.
// Needs N >= 6. Returns false for too few or non-finite points, coplanar 3D
// points (the 12-unknown system then has a null space of dimension > 1) or
// repeated points.
bool ResectionDlt(const std::vector<Eigen::Vector2d>& points2D_px,
                  const std::vector<Eigen::Vector3d>& points3D,
                  Eigen::Matrix3x4d* P);

// P ~ K [R | t] by RQ decomposition of the left 3 x 3 block: K upper
// triangular with positive diagonal and K(2,2) = 1, R with det +1
// (cam_from_world = (R, t)). The overall sign of P is chosen so that
// det(P_3x3) > 0.
// Reference: Hartley & Zisserman, 2nd ed., 6.2.4 and A4.1.1.
// Returns false if P is non-finite or its left 3 x 3 block is singular.
bool DecomposeProjectionMatrix(const Eigen::Matrix3x4d& P, Eigen::Matrix3d* K,
                               Rigid3d* cam_from_world);

}  // namespace mvg
