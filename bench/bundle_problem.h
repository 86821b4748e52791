// Generated bundle-adjustment problems with ground truth, for the scale
// measurements (bench/bundle_gen.cc, scripts/bundle-scale) and the tests.
//
// An aerial survey: cameras on a square grid (spacing 1) at height 2 looking
// down, each rotated by `tilt_deg` at random; points spread uniformly over
// the grid's footprint with heights in [0, max_point_height]. The field of view is chosen
// so that a camera's footprint covers `observations_per_point` grid cells, so
// a point is seen by about that many cameras, and the point density so that
// an image sees about `points_per_image` points. Observations are the exact
// projections plus Gaussian noise; points seen fewer than twice are dropped.
#pragma once

#include <cstdint>
#include <vector>

#include "lib/scene/reconstruction.h"

namespace mvg::bench {

struct BundleProblemOptions {
  uint64_t seed = 1;
  int num_images = 100;
  int points_per_image = 300;  // Observations per image, roughly.
  double observations_per_point = 6;
  CameraModelId camera_model = CameraModelId::kPinhole;
  bool shared_camera = true;  // One camera for all images, else one each.
  int image_size = 1000;      // Square images.
  double noise_px = 0.5;
  // Orbit instead of the survey: the images on a circle of radius 3 (heights
  // alternating +-1) looking at the origin, `points_per_image` points in a
  // ball of radius 1.5 around it, each seen by every image it projects into
  // (an object-centred capture like mvg-render's scenes).
  bool orbit = false;
  double tilt_deg = 3;          // Random rotation of each camera off nadir.
  double max_point_height = 0.3;  // Points' heights in [0, this]; cameras at 2.
};

struct BundleProblem {
  Reconstruction truth;  // True poses, cameras, points; noisy observations.
  double extent = 0;     // Diagonal of the points' bounding box.
};

BundleProblem MakeBundleProblem(const BundleProblemOptions& options);

// Perturbs every pose by a rotation of `rotation_deg` about a random axis
// and a centre shift of `center_fraction` x extent in a random direction,
// every point by `point_fraction` x extent, and scales focal lengths by
// (1 + focal_fraction); distortion parameters are set to zero. Seeded.
void PerturbBundleProblem(uint64_t seed, double extent, double rotation_deg, double center_fraction,
                          double point_fraction, double focal_fraction, Reconstruction* reconstruction);

// Rotation errors (degrees) of every image of `truth` after the similarity
// that best maps the estimate's points3D onto the true ones (Umeyama; the
// estimate has the truth's ids). The points rather than the camera centres:
// a survey's centres lie in a plane, whose small height errors would tilt a
// centre-based alignment by more than the poses' own errors.
std::vector<double> AlignedRotationErrorsDeg(const Reconstruction& truth, const Reconstruction& estimate);

}  // namespace mvg::bench
