// Zhang's planar calibration (closed-form part).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "lib/geometry/rigid3d.h"

namespace mvg {

// For each view, the homography H ~ K [r1 r2 t] from target-plane points
// (X, Y, 0) to pixels (4 or more points, normalized DLT via Homography4Point);
// then the image of the absolute conic B = K^-T K^-1 from the constraints
// h1^T B h2 = 0 and h1^T B h1 = h2^T B h2 of every view (plus B12 = 0 when
// zero_skew), as the null vector of the stacked V b = 0 (b = [B11 B12 B22 B13
// B23 B33]); K from the Cholesky factor of B, and per view r1 = l K^-1 h1,
// r2 = l K^-1 h2, r3 = r1 x r2, t = l K^-1 h3 with l = 1 / |K^-1 h1| and the
// sign giving t_z > 0, [r1 r2 r3] projected to the nearest rotation.
// Pixels are pre-normalized by an upper-triangular similarity (centroid and
// mean distance of all image points) so that B is well conditioned; K is
// mapped back, so it is in the frame of the input pixels.
// Reference: Zhang, "A flexible new technique for camera calibration",
// PAMI 2000, section 3.1 and appendix B.
// Needs 3 or more views, or 2 views with zero_skew (then K(0,1) = 0 exactly).
// Returns false (outputs unspecified) for too few views or points per view,
// mismatched sizes, non-finite input, a failed homography, or a B that is not
// definite (e.g. all target planes parallel, or pure translation between
// views).
bool CalibrateZhang(const std::vector<std::vector<Eigen::Vector2d>>& points2D_px_per_view,
                    const std::vector<std::vector<Eigen::Vector2d>>& target_points_xy_per_view,
                    Eigen::Matrix3d* K, std::vector<Rigid3d>* cams_from_target,
                    bool zero_skew = true);

}  // namespace mvg
