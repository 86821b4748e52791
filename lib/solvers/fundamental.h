// Fundamental-matrix solvers and the F <-> E conversions.
//
// Convention: x2^T F x1 = 0 for corresponding points x1 (image 1) and x2
// (image 2), both homogeneous [u, v, 1]. The points may be pixels (any
// consistent 2D frame): the solvers normalize internally (Hartley), so the
// returned F lives in the frame of the input points.
//
// Interface (see STYLE.md): the output vector is cleared, the solutions are
// appended, and their count is returned; degenerate input gives 0.
// Every returned F has rank 2 and Frobenius norm 1.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace mvg {

// Normalized 8-point algorithm: Hartley normalization of both point sets
// (centroid to the origin, mean distance sqrt(2)), the least-squares null
// vector of the N x 9 system x2^T F x1 = 0, rank-2 enforcement by zeroing
// the smallest singular value, and de-normalization.
// Reference: Hartley, "In defense of the eight-point algorithm", PAMI 1997.
// Needs points1.size() == points2.size() >= 8. Returns 1 solution, or 0 for
// too few or non-finite points, all points repeated/collinear in an image
// (normalization fails), or a null space of dimension > 1 to within
// numerical precision (e.g. all points on a plane seen by both cameras,
// which gives a family of F).
int FundamentalMatrix8Point(const std::vector<Eigen::Vector2d>& points1,
                            const std::vector<Eigen::Vector2d>& points2,
                            std::vector<Eigen::Matrix3d>* Fs);

// 7-point algorithm: the 2-dimensional null space {F1, F2} of the 7 x 9
// system, then det(F1 + a F2) = 0 (and F = F2 for a -> infinity), a cubic
// with 1 or 3 real roots. Hartley normalization as above.
// Reference: Hartley & Zisserman, "Multiple View Geometry", 2nd ed., 11.1.2.
// Needs exactly 7 correspondences (returns 0 otherwise); up to 3 solutions.
// Degenerate (null space of dimension > 2, e.g. points on a plane, or
// non-finite/repeated points) -> 0.
int FundamentalMatrix7Point(const std::vector<Eigen::Vector2d>& points1,
                            const std::vector<Eigen::Vector2d>& points2,
                            std::vector<Eigen::Matrix3d>* Fs);

// F = K2^-T E K1^-1, scaled to Frobenius norm 1 (x2_px^T F x1_px = 0 when
// x2_n^T E x1_n = 0 with x_n = K^-1 x_px).
Eigen::Matrix3d FundamentalFromEssential(const Eigen::Matrix3d& E, const Eigen::Matrix3d& K1,
                                         const Eigen::Matrix3d& K2);
// E = K2^T F K1, scaled to Frobenius norm 1. The result is not projected to
// the essential manifold (use ProjectToEssential for that).
Eigen::Matrix3d EssentialFromFundamental(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K1,
                                         const Eigen::Matrix3d& K2);

}  // namespace mvg
