// Rules that reject verified pairs which the rest of the data contradicts:
// repeated structure (two faces of a box, a facade's identical windows) can
// give a pair many matches that a wrong geometry explains. Applied after
// verification (mvg-match --verify):
//
// - known cameras: a pair of calibrated images whose matches E (with those
//   cameras) does not explain but F does (configuration UNCALIBRATED, or
//   PLANAR_OR_PANORAMIC) contradicts its cameras: rejected (on repeated
//   structure these are the wrong pairs, e.g. windows of different walls);
// - inlier ratio: a pair keeps its geometry only if its inliers are at least
//   min_inlier_ratio of its matches;
// - rotation cycles (calibrated pairs, whose cam2_from_cam1 is known up to the
//   translation's scale): for every triplet of images (i, j, k) whose three
//   pairs are verified with a pose, R_ik should equal R_jk R_ij; a triplet
//   whose cycle rotation exceeds max_cycle_error_deg is bad. Greedily, the
//   pair with the most bad triplets beyond its good ones is rejected and its
//   triplets forgotten, until every pair has at least as many good triplets
//   as bad. Pairs in no triplet are kept.
// Rejected pairs become DEGENERATE with no inliers and zero matrices.
#pragma once

#include <cstddef>
#include <map>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/scene/features.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {

// The inlier threshold of the verification in mvg-match --verify and
// mvg-sfm --images. 1 px when every image's camera is known (--cameras): at
// 4 px wrong matches near their epipolar lines pass (98.0-98.7% correct
// verified matches at 4 px, 99.2-99.3% at 1 px on the rendered scenes of
// docs/match.md). COLMAP's 4 px when the cameras are guesses (the photos'
// case): the matches between 1 and 4 px are mostly of coarse keypoints
// (Lund door: 1.5% more inliers at 4 px, 65% of them of scale > 4 px against
// 16% of all inliers), whose positions are less precise, and without them
// the mapper's model is twice as far from COLMAP's reference (docs/sfm.md).
constexpr double kVerificationMaxErrorKnownCamerasPx = 1.0;
constexpr double kVerificationMaxErrorGuessedCamerasPx = 4.0;
inline double VerificationMaxErrorPx(bool cameras_known) {
  return cameras_known ? kVerificationMaxErrorKnownCamerasPx : kVerificationMaxErrorGuessedCamerasPx;
}

struct PairConsistencyOptions {
  bool reject_uncalibrated = true;  // The known-cameras rule.
  double min_inlier_ratio = 0.0;  // In [0, 1]; 0 disables.
  double max_cycle_error_deg = 5.0;  // > 0.
  // Throws std::invalid_argument naming the bad field and its value.
  void Check() const;
};

struct PairConsistencyStats {
  size_t num_rejected_uncalibrated = 0;
  size_t num_rejected_ratio = 0;
  size_t num_rejected_cycles = 0;
  size_t num_triplets = 0;
  size_t num_bad_triplets = 0;  // Before any rejection.
};

// Applies the rules to `geometries` (one per pair of `features`, in order).
// A pair's rotation is used when both images' cameras are in `cameras` and
// its configuration has a pose (CALIBRATED, PLANAR, PANORAMIC).
PairConsistencyStats RejectInconsistentPairs(const PairConsistencyOptions& options, const FeatureMatches& features,
                                             const std::map<camera_t, Camera>& cameras,
                                             std::vector<TwoViewGeometry>* geometries);

}  // namespace mvg
