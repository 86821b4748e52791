// The correspondence graph of COLMAP's scene layer: a node per observation
// (image_id, point2D_idx), an edge per verified match between two images.
// Tracks are its connected components; the incremental mapper walks it to
// find the 2D-3D correspondences of the next image and to continue tracks.
//
// Storage is per image and per point2D (std::map by id, vectors sorted by
// (image_id, point2D_idx)), so every query answers in a deterministic order.
#pragma once

#include <cstddef>
#include <map>
#include <utility>
#include <vector>

#include "lib/scene/features.h"
#include "lib/scene/reconstruction.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {

class CorrespondenceGraph {
 public:
  // Adds an image with num_points2D observations. Throws
  // std::invalid_argument if the image exists already.
  void AddImage(image_t image_id, size_t num_points2D);

  // Adds the matches of a verified pair (the inlier matches of its two-view
  // geometry) as edges in both directions. A match repeated, or one whose
  // keypoint is already linked to another keypoint of the other image, is
  // skipped (the first one wins) so that no observation has two
  // correspondences in one image; returns the number added. Throws
  // std::invalid_argument for unknown or equal images and indices out of
  // range (programmer error: the inputs were validated when read).
  size_t AddCorrespondences(image_t image_id1, image_t image_id2, const std::vector<FeatureMatch>& matches);

  bool ExistsImage(image_t image_id) const { return images_.count(image_id) != 0; }
  size_t NumImages() const { return images_.size(); }
  size_t NumPoints2D(image_t image_id) const;
  // Observations of the image with at least one correspondence.
  size_t NumObservationsForImage(image_t image_id) const;
  // Edges from the image's observations (a point matched in 3 images counts 3).
  size_t NumCorrespondencesForImage(image_t image_id) const;
  size_t NumCorrespondencesBetweenImages(image_t image_id1, image_t image_id2) const;
  // Every pair with correspondences, (smaller id, larger id) -> count, by id.
  const std::map<std::pair<image_t, image_t>, size_t>& ImagePairs() const { return pair_counts_; }

  // The direct correspondences of one observation, sorted by image id.
  const std::vector<TrackElement>& FindCorrespondences(image_t image_id, point2D_t point2D_idx) const;
  bool HasCorrespondences(image_t image_id, point2D_t point2D_idx) const {
    return !FindCorrespondences(image_id, point2D_idx).empty();
  }
  // Observations reached within `transitivity` edges (breadth first),
  // without the observation itself, sorted by (image_id, point2D_idx).
  std::vector<TrackElement> FindTransitiveCorrespondences(image_t image_id, point2D_t point2D_idx,
                                                          size_t transitivity) const;
  // The correspondences between two images as matches from image 1 into
  // image 2, by point2D_idx1.
  std::vector<FeatureMatch> FindCorrespondencesBetweenImages(image_t image_id1, image_t image_id2) const;

 private:
  struct ImageNode {
    std::vector<std::vector<TrackElement>> correspondences;  // Per point2D.
    size_t num_observations = 0;
    size_t num_correspondences = 0;
  };
  const ImageNode& Node(image_t image_id) const;
  std::map<image_t, ImageNode> images_;
  std::map<std::pair<image_t, image_t>, size_t> pair_counts_;
};

// The graph of the verified pairs: every image of `features` with its
// keypoints, and the inlier matches of every geometry (a geometry naming an
// image that `features` lacks throws std::invalid_argument). Geometries
// without inliers (degenerate) add nothing.
CorrespondenceGraph BuildCorrespondenceGraph(const FeatureMatches& features,
                                             const std::vector<TwoViewGeometry>& geometries);

}  // namespace mvg
