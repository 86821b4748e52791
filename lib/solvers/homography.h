// Homography estimation and decomposition.
//
// Convention: x2 ~ H x1 (equality up to a non-zero scale) for homogeneous
// points x1 = [u1, v1, 1], x2 = [u2, v2, 1]. Any consistent 2D frames work
// (pixels or normalized coordinates); the DLT normalizes internally.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "lib/geometry/rigid3d.h"

namespace mvg {

// Homography from 4 or more correspondences.
// Exactly 4: the closed-form projective-basis solution H = B2 B1^-1, where
// B_i maps the canonical frame (e1, e2, e3, e1+e2+e3) to the four points
// (Hartley & Zisserman, 2nd ed., exercise 4.1 / Semple & Kneebone).
// More than 4: normalized DLT (Hartley normalization, least-squares null
// vector of the 2N x 9 system [x2]_x H x1 = 0; H&Z algorithm 4.2).
// Output: 1 solution, scaled to Frobenius norm 1 with H(2,2) >= 0.
// Degenerate -> 0: fewer than 4 or non-finite points, three of four minimal
// points collinear (to a relative tolerance) in either image, or (N > 4) a
// null space of dimension > 1.
int Homography4Point(const std::vector<Eigen::Vector2d>& points1,
                     const std::vector<Eigen::Vector2d>& points2,
                     std::vector<Eigen::Matrix3d>* Hs);

// Decomposes a calibrated (normalized) homography H = K2^-1 H_px K1, for a
// plane n^T X = d (d > 0) in camera 1, into H ~ R + t n^T / d, with
// cam2_from_cam1 = (R, t / d): the translation is scaled by the inverse plane
// distance. normals[i] is the unit plane normal n in camera 1.
// H is first scaled so that its middle singular value is 1 and det H > 0
// (true whenever both cameras are on the same side of the plane).
// Reference: Ma, Soatto, Kosecka & Sastry, "An Invitation to 3-D Vision",
// 2004, section 5.3.3 (Faugeras & Lustman's SVD method).
// Returns 4 candidates (two physically distinct pairs (R, t, n) and
// (R, -t, -n)); use the visibility test n^T x1 > 0 on observed rays to
// choose. Pure rotation (all singular values equal) returns 1 solution with
// t = 0 and n = 0 (flagged by the zero normal). Non-finite or singular H -> 0.
int DecomposeHomography(const Eigen::Matrix3d& H, std::vector<Rigid3d>* cam2_from_cam1,
                        std::vector<Eigen::Vector3d>* normals);

}  // namespace mvg
