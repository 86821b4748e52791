// The manifold of a camera's parameters in refinement: the parameters that
// are not refined held constant, and, for a model with two focal lengths
// whose aspect ratio is not refined, the second focal length tied to the
// first. A step of d on fx then moves fy by (fy / fx) d, so fy / fx stays
// what it was: square pixels stay square. Without the tie it is Ceres's
// SubsetManifold.
//
// Why: on an orbit (every view looking at one centre from one elevation) the
// aspect ratio is nearly unobservable, so a free fy follows the noise. From
// 1.2 x the larger side, a 30-view OPENCV orbit rendered at fx = fy = 520
// ended at fx 550, fy 953 with fx and fy refined apart (docs/sfm.md).
#pragma once

#include <ceres/manifold.h>

#include <vector>

#include "lib/camera/camera.h"

namespace mvg {

// Which groups of a camera's parameters a refinement moves.
struct CameraRefinement {
  bool focal_length = true;
  bool principal_point = false;
  bool extra_params = true;  // Distortion.
  // With focal_length, on a model with two focal lengths (PINHOLE, OPENCV,
  // OPENCV_FISHEYE, FULL_OPENCV): fx and fy move apart; false: fy follows fx
  // at the ratio it has (COLMAP refines them apart).
  bool aspect_ratio = true;
  bool Any() const { return focal_length || principal_point || extra_params; }
};

// The parameters a refinement moves: the free indices (ascending), and
// fy_per_fx > 0 when the second focal length (index 1, then not in `free`)
// follows the first (index 0).
struct CameraTangent {
  std::vector<int> free;
  double fy_per_fx = 0;
};

CameraTangent CameraTangentOf(const Camera& camera, const CameraRefinement& refinement);

class CameraParamsManifold : public ceres::Manifold {
 public:
  CameraParamsManifold(int num_params, CameraTangent tangent);

  int AmbientSize() const override { return num_params_; }
  int TangentSize() const override { return static_cast<int>(tangent_.free.size()); }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  // The least-squares tangent step from x to y (exact when y - x lies in
  // the tangent space).
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;

 private:
  int num_params_;
  CameraTangent tangent_;
};

}  // namespace mvg
