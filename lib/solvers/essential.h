// Essential-matrix solvers and decomposition.
//
// Convention: x2^T E x1 = 0 with x1, x2 bearing vectors (or normalized image
// coordinates [x, y, 1]) in cameras 1 and 2, and E = [t]_x R for
// cam2_from_cam1 = (R, t), i.e. x_in_cam2 = R x_in_cam1 + t.
// Rays need not be unit length; any positive multiple is fine.
//
// Interface (see STYLE.md): output vector cleared, solutions appended, count
// returned; degenerate input gives 0. Every returned E has Frobenius norm
// sqrt(2) and singular values (1, 1, 0) up to rounding.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "lib/geometry/rigid3d.h"

namespace mvg {

// Five-point relative pose: the 4-dimensional null space of the 5 x 9
// epipolar system, E = x X + y Y + z Z + W, the ten cubic constraints
// det(E) = 0 and 2 E E^T E - tr(E E^T) E = 0, Gauss-Jordan elimination of
// the 10 x 20 monomial matrix, Nister's 3 x 3 hidden-variable matrix B(z)
// whose determinant is a degree-10 polynomial in z, real roots by Sturm
// sequences, and x, y from the null vector of B(z).
// Reference: Nister, "An efficient solution to the five-point relative pose
// problem", PAMI 2004.
// Needs exactly 5 correspondences (returns 0 otherwise); up to 10 solutions.
// Degenerate input (repeated rays, non-finite values, rank-deficient 5 x 9
// system) returns 0. Pure rotation (t = 0) is a degenerate case of the
// problem itself: solutions may be returned but their t is arbitrary.
int EssentialMatrix5Point(const std::vector<Eigen::Vector3d>& rays1,
                          const std::vector<Eigen::Vector3d>& rays2,
                          std::vector<Eigen::Matrix3d>* Es);

// Linear 8-point essential matrix: least-squares null vector of the N x 9
// system, then projection to the essential manifold (singular values set to
// (1, 1, 0)). Rays are scaled to unit length first for conditioning.
// Reference: Longuet-Higgins, Nature 1981; Hartley & Zisserman 11.7.3.
// Needs N >= 8 (returns 0 otherwise); 1 solution. Degenerate (null space of
// dimension > 1, non-finite input) -> 0.
int EssentialMatrix8Point(const std::vector<Eigen::Vector3d>& rays1,
                          const std::vector<Eigen::Vector3d>& rays2,
                          std::vector<Eigen::Matrix3d>* Es);

// E = [t]_x R for cam2_from_cam1 = (R, t) (not normalized).
Eigen::Matrix3d EssentialFromRelativePose(const Rigid3d& cam2_from_cam1);

// The nearest essential matrix in the Frobenius norm: U diag(s, s, 0) V^T
// with s = 1 (so ||E||_F = sqrt(2)).
Eigen::Matrix3d ProjectToEssential(const Eigen::Matrix3d& M);

// The four (R, t) with E ~ [t]_x R: R in {U W V^T, U W^T V^T}, t = +-u3
// (unit length), with det U = det V = +1.
// Reference: Hartley & Zisserman, result 9.19.
// Returns 4, or 0 if E is non-finite or its two largest singular values are
// not equal to within 10% (i.e. not close to an essential matrix) or zero.
int DecomposeEssentialMatrix(const Eigen::Matrix3d& E,
                             std::array<Rigid3d, 4>* cam2_from_cam1);

// Decomposes E and picks the (R, t) with the most correspondences in front of
// both cameras (cheirality: each pair is triangulated with the midpoint
// method and must have positive depth in both cameras and be finite).
// ||t|| = 1. in_front (optional, may be null) is resized to rays1.size() and
// holds 1 for the points in front for the chosen pose.
// Returns that number of points (0 if decomposition fails, sizes differ, or
// no point is in front of both cameras for any of the four poses; then
// *cam2_from_cam1 is left unchanged).
int RelativePoseFromEssential(const Eigen::Matrix3d& E, const std::vector<Eigen::Vector3d>& rays1,
                              const std::vector<Eigen::Vector3d>& rays2,
                              Rigid3d* cam2_from_cam1, std::vector<char>* in_front);

}  // namespace mvg
