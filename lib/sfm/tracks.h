// Tracks from pairwise matches: union-find over observations
// (image_id, point2D_idx) joined by matches; a component that holds two
// different keypoints of one image is a conflict and is split.
#pragma once

#include <vector>

#include "lib/scene/reconstruction.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {

struct TrackBuildOptions {
  // Split conflicting components (else drop them).
  bool split_conflicts = true;
  size_t min_track_length = 2;
};

struct TrackBuildStats {
  size_t num_observations = 0;          // Distinct (image, keypoint) in any match.
  size_t num_components = 0;            // Union-find components.
  size_t num_conflicting_components = 0;
  size_t num_tracks = 0;                // Output tracks.
  size_t num_rejected_matches = 0;      // Matches not followed while splitting.
};

// Components without conflicts become tracks as they are. A conflicting
// component is rebuilt by a conflict-free union over its matches, those that
// close more triangles (a third keypoint matched to both ends) first, then in
// order of ascending cost when `match_costs` is given (one vector per pair, one cost
// per match, e.g. the epipolar error), else in input order (pair order, then
// match order), ties by input order: a match joins two partial tracks
// only if they share no image, so each resulting track has at most one
// keypoint per image. Tracks shorter than min_track_length are dropped.
// Output is deterministic: elements sorted by (image_id, point2D_idx) and
// tracks sorted by their first element. Matches within one image
// (image_id1 == image_id2) are ignored.
std::vector<std::vector<TrackElement>> BuildTracks(const TrackBuildOptions& options,
                                                   const std::vector<ImagePairMatches>& pairs,
                                                   TrackBuildStats* stats = nullptr,
                                                   const std::vector<std::vector<double>>* match_costs = nullptr);

}  // namespace mvg
