// Scoring keypoint matches against the rendering rig's ground truth
// (mvg-render's gt/ model and depth/ maps, docs/render.md).
//
// A match (x1 in image 1, x2 in image 2) is correct when x1, lifted to the
// world with image 1's true depth and pose and projected into image 2 with
// its true camera, lands within max_error_px of x2 and is visible there
// (a surface seen by image 2 at that position has the point's depth within
// visibility_tolerance, so occluded transfers do not count).
//
// Depth at a position: the planar interpolation of lib/io/depth_map.h
// (InterpolateDepth) where the 4x4 pixels around it lie on one plane; else
// (silhouettes, creases, a floor seen at a grazing angle) each surface pixel
// of the 2x2 around it gives two hypotheses, its inverse depth carried to the
// position along its surface's slope and its own depth, and any may make the match
// correct (a keypoint on an edge belongs to one of its sides). When x1's
// depth is not planar and no hypothesis transfers it, the match is also
// correct if x2, whose depth is planar, transfers onto x1 the same way (at
// the silhouette of a round object every hypothesis at x1 can miss). A first
// keypoint with no surface around it (the background) cannot be transferred:
// the match counts as wrong and as `no_depth`.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "lib/io/depth_map.h"
#include "lib/io/features.h"
#include "lib/scene/reconstruction.h"

namespace mvg {

// The truth of a rendered data set: the gt model and each view's depth map.
struct RigTruth {
  Reconstruction model;                         // gt/ (true cameras, poses, tracks).
  std::map<std::string, image_t> image_by_name;  // gt image names.
  std::map<image_t, ViewTruth> views;           // Only the views loaded.
};

// Reads DIR/gt (COLMAP model) and the depth maps DIR/depth/NAME.depth of the
// gt images named in `names` (all when empty). False with the reason when
// the model or a depth map is missing or malformed, or a depth map's size
// differs from its camera's.
bool ReadRigTruth(const std::string& dir, const std::vector<std::string>& names, RigTruth* truth,
                  std::string* error);

struct MatchScoringOptions {
  double max_error_px = 2;              // Transfer error for a correct match.
  double visibility_tolerance = 0.01;   // Relative depth agreement in image 2.
  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct PairMatchScore {
  image_t image_id1 = kInvalidImageId;  // Ids of the scored file.
  image_t image_id2 = kInvalidImageId;
  std::string name1, name2;
  size_t num_matches = 0;
  size_t num_correct = 0;
  size_t num_no_depth = 0;  // First keypoint on no surface (also wrong).
  double Precision() const { return num_matches ? static_cast<double>(num_correct) / num_matches : 0.0; }
};

struct MatchScore {
  std::vector<PairMatchScore> pairs;  // In the order of the scored pairs.
  size_t num_matches = 0;
  size_t num_correct = 0;
  size_t num_no_depth = 0;
  double Precision() const { return num_matches ? static_cast<double>(num_correct) / num_matches : 0.0; }
  // Median over pairs with matches of num_correct (0 without pairs).
  double MedianCorrectPerPair() const;
};

// True when the match (xy1 in view 1, xy2 in view 2) is correct as above;
// *no_depth (if given) is set when xy1 has no surface around it.
bool IsCorrectMatch(const ViewTruth& view1, const ViewTruth& view2, const Eigen::Vector2d& xy1,
                    const Eigen::Vector2d& xy2, const MatchScoringOptions& options, bool* no_depth = nullptr);

// Scores every pair of `features`; images are found in the truth by name.
// False with the reason when an image of a pair has no truth (name unknown or
// depth map not loaded); bad options throw (Check). `threads` (0 = all cores)
// does not change the result.
bool ScoreMatches(const FeatureMatches& features, const RigTruth& truth, const MatchScoringOptions& options,
                  int threads, MatchScore* score, std::string* error);

// The rig's true tracks as keypoints and matches: each gt image's points2D
// as its keypoints (same ids and names), and for every pair of images that
// share 3D points one match per shared point. Every such match is correct.
FeatureMatches TrueTrackMatches(const Reconstruction& truth);

}  // namespace mvg
