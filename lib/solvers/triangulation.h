// Triangulation of a 3D point from two or more calibrated views.
//
// Convention: cams_from_world[i] = [R_i | t_i] (e.g. Rigid3d::ToMatrix()),
// points are normalized image coordinates (x, y) with x_i ~ [R_i | t_i] [X; 1],
// i.e. (x, y) = (X_cam / Z_cam, Y_cam / Z_cam).
// Every function returns false (and leaves the output untouched) for
// non-finite input, fewer than two views, or a point that cannot be
// determined (parallel rays / point at infinity, i.e. the homogeneous
// coordinate is 0 to within precision). They do NOT test cheirality; use
// HasPositiveDepth for that.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "lib/geometry/rigid3d.h"

namespace mvg {

// Linear (homogeneous) DLT: X is the least-squares null vector of the
// 2N x 4 system x_i P_i3^T - P_i1^T, y_i P_i3^T - P_i2^T (each row scaled to
// unit norm for invariance to the depth of each view).
// Reference: Hartley & Zisserman, 2nd ed., 12.2.
bool TriangulateDlt(const std::vector<Eigen::Matrix3x4d>& cams_from_world,
                    const std::vector<Eigen::Vector2d>& points,
                    Eigen::Vector3d* point3D_in_world);

// The point minimizing the sum of squared distances to the N viewing rays
// (the midpoint of the common perpendicular for N = 2).
// Reference: Hartley & Sturm, "Triangulation", CVIU 1997, section 5.3.
bool TriangulateMidpoint(const std::vector<Eigen::Matrix3x4d>& cams_from_world,
                         const std::vector<Eigen::Vector2d>& points,
                         Eigen::Vector3d* point3D_in_world);

// Two-view optimal triangulation: corrects (p1, p2) to the closest pair (in
// the normalized image plane, L2) that satisfies the epipolar constraint
// exactly, with Lindstrom's two-iteration scheme (niter2), then intersects
// the corrected rays.
// Reference: Lindstrom, "Triangulation made easy", CVPR 2010.
// Returns false also when the two camera centres coincide (E = 0).
bool TriangulateOptimal(const Eigen::Matrix3x4d& cam1_from_world,
                        const Eigen::Matrix3x4d& cam2_from_world, const Eigen::Vector2d& p1,
                        const Eigen::Vector2d& p2, Eigen::Vector3d* point3D_in_world);

// The angle in degrees at point3D between the rays to the two camera centres
// (0 for coincident centres or a point on the baseline's extension).
double TriangulationAngleDeg(const Eigen::Vector3d& center1_in_world,
                             const Eigen::Vector3d& center2_in_world,
                             const Eigen::Vector3d& point3D_in_world);

// Cheirality: true if the point is finite and has depth (third row of
// [R | t] [X; 1]) > min_depth in every view.
bool HasPositiveDepth(const std::vector<Eigen::Matrix3x4d>& cams_from_world,
                      const Eigen::Vector3d& point3D_in_world, double min_depth = 0.0);

}  // namespace mvg
