// Absolute pose (PnP) solvers: bearing vectors and world points in,
// cam_from_world out.
//
// Convention: lambda_i * x_i = R * X_i + t with lambda_i > 0, where x_i are
// rays in the camera frame (any positive scale; unit vectors or normalized
// coordinates [x, y, 1]) and X_i are points in the world frame;
// cam_from_world = (R, t).
//
// Interface (see STYLE.md): output vector cleared, solutions appended, count
// returned; degenerate input gives 0, never a non-finite pose.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "lib/geometry/rigid3d.h"

namespace mvg {

// Minimal absolute pose from 3 points. Solves the three distance equations
// lambda_i^2 + lambda_j^2 - 2 b_ij lambda_i lambda_j = |X_i - X_j|^2 with
// b_ij = x_i . x_j (unit rays) by diagonalizing a degenerate member of the
// pencil of the two homogenized conics, then quadratic in lambda_2 / lambda_3,
// Gauss-Newton refinement of the lambdas, and R, t from the three points.
// Reference: Persson & Nordberg, "Lambda Twist: An Accurate Fast Robust
// Perspective Three Point (P3P) Solver", ECCV 2018.
// Up to 4 solutions, all with positive depths. Degenerate -> 0: collinear or
// repeated world points, parallel rays, non-finite input.
int P3P(const std::array<Eigen::Vector3d, 3>& rays_in_cam,
        const std::array<Eigen::Vector3d, 3>& points3D_in_world,
        std::vector<Rigid3d>* cams_from_world);

// The 4th-point disambiguation helper: the index of the candidate whose
// predicted ray R X4 + t is closest in angle to ray4_in_cam (points behind the
// camera count as 180 degrees), or -1 if candidates is empty or every
// candidate gives a non-finite prediction. *angle_deg (optional) receives
// that candidate's angular error in degrees.
int SelectPoseByFourthPoint(const std::vector<Rigid3d>& cams_from_world,
                            const Eigen::Vector3d& ray4_in_cam,
                            const Eigen::Vector3d& point4_in_world,
                            double* angle_deg = nullptr);

// EPnP: the world points as barycentric combinations of 4 control points
// (centroid + principal axes), or 3 when the points are coplanar (smallest
// principal standard deviation below 1e-4 of the largest), the 2N x 12
// (or 2N x 9) system of the camera-frame control points from the tangent-plane
// constraints of each ray, betas for null-space dimensions 1..4 (1..3 planar)
// from the control-point distances, Gauss-Newton on the betas, R, t by
// Procrustes, the lowest-reprojection candidate, and a final Gauss-Newton on
// the pose (angular residuals in the tangent plane of each ray).
// Deviation from the paper: with 4 or 5 non-coplanar points (null space of
// dimension 4 or 2, where the linearized betas are poor), the P3P solutions
// of the first three points also compete on the residual of all points.
// Reference: Lepetit, Moreno-Noguer & Fua, "EPnP: An accurate O(n) solution
// to the PnP problem", IJCV 2009.
// Needs N >= 4 (N >= 4 also for the planar case); returns 1 solution, or 0
// for too few, collinear, repeated or non-finite points.
int EPnP(const std::vector<Eigen::Vector3d>& rays_in_cam,
         const std::vector<Eigen::Vector3d>& points3D_in_world,
         std::vector<Rigid3d>* cams_from_world);

// Linear DLT PnP: the 12 entries of [R | t] (up to scale) as the
// least-squares null vector of the 2N x 12 system b_k^T [R | t] [X; 1] = 0,
// with b_1, b_2 an orthonormal basis of the plane orthogonal to each ray,
// after normalizing the world points (centroid, mean distance sqrt(3)).
// The scale is fixed by the singular values of the left 3 x 3 block, the
// sign by positive depths, and R is projected to the nearest rotation.
// Reference: Hartley & Zisserman, 2nd ed., 7.1 (DLT resection), calibrated.
// Needs N >= 6; returns 1 solution, or 0 for too few, non-finite,
// coplanar (null space of dimension > 1) or repeated points.
int DltPnP(const std::vector<Eigen::Vector3d>& rays_in_cam,
           const std::vector<Eigen::Vector3d>& points3D_in_world,
           std::vector<Rigid3d>* cams_from_world);

}  // namespace mvg
