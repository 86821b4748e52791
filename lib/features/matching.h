// Descriptor matching of image pairs: COLMAP 3.8's rules (best match by the
// largest dot product of the uint8 RootSIFT descriptors, distance
// acos(dot / 512^2), ratio test, maximum distance, mutual best match, a cap on
// the matches per pair) with two ways of finding the nearest neighbours:
//
// - kBruteForce: every descriptor pair, a float GEMM (Eigen) tile by tile. The
//   products of uint8 descriptors are integers below 2^24, exact in float, so
//   the result does not depend on the summation order. The reference.
// - kCascadeHash: cascade hashing (Cheng, Leng, Wu, Cui, Lu, "Fast and
//   Accurate Image Matching with Cascade Hashing for 3D Reconstruction",
//   CVPR 2014; as OpenMVG's CascadeHasher): per image, once, a 128-bit
//   binary code (signs of random projections of the mean-free descriptor)
//   and 12 bucket tables of 8-bit codes; a query takes the other image's
//   descriptors sharing a bucket, keeps the nearest by Hamming distance
//   (at least cascade_num_candidates, whole Hamming rings) and ranks those
//   by the exact dot product. The default: about 20x faster than brute force at 8192
//   features (docs/match.md), and finds nearly all of its matches.
//
// Every function is deterministic: per pair work depends on the two images
// (and the hashing seed) only, ties go to the smaller index.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lib/scene/features.h"
#include "lib/util/thread_pool.h"

namespace mvg {

enum class MatcherType { kBruteForce, kCascadeHash };

struct MatchingOptions {
  MatcherType matcher = MatcherType::kCascadeHash;
  // Lowe's ratio test on acos distances (COLMAP 0.8), in (0, 1]; 1 disables.
  bool ratio_test = true;
  double max_ratio = 0.8;
  // Largest acos(dot / 512^2) of a match (COLMAP 0.7), in (0, pi/2].
  double max_distance = 0.7;
  // Keep a match only when each keypoint is the other's best (COLMAP's
  // cross_check).
  bool cross_check = true;
  // More matches than this: the first ones by index in image 1 (COLMAP
  // 32768), >= 1.
  int max_num_matches = 32768;
  // Cascade hashing: candidates of a query ranked by the exact distance (the
  // nearest whole Hamming rings holding at least this many), >= 1.
  int cascade_num_candidates = 10;
  // Seed of the cascade hashing projections.
  uint64_t seed = 0;

  // Throws std::invalid_argument naming the bad field and its value.
  void Check() const;
};

// The per-image index of the cascade hasher (built once, reused by every
// pair of the image). Opaque.
struct CascadeHashIndex;

// Matches over many pairs: the images' indices are built once. Keypoints
// must have descriptor_dim 128 (or no keypoints).
class Matcher {
 public:
  // `images` must outlive the matcher. The cascade hasher's descriptor mean
  // is taken over every image given (so a run's matches depend on its
  // images, not on which pairs it matches).
  Matcher(const MatchingOptions& options, const std::vector<const ImageKeypoints*>& images, int threads);
  ~Matcher();
  Matcher(const Matcher&) = delete;
  Matcher& operator=(const Matcher&) = delete;

  // The matches of images[i1] and images[i2] (idx1 into i1), sorted by idx1.
  std::vector<FeatureMatch> Match(size_t i1, size_t i2) const;

 private:
  MatchingOptions options_;
  std::vector<const ImageKeypoints*> images_;
  std::vector<std::unique_ptr<CascadeHashIndex>> indices_;
};

// One-off matching of two images with `options`.
std::vector<FeatureMatch> MatchDescriptors(const ImageKeypoints& image1, const ImageKeypoints& image2,
                                           const MatchingOptions& options);

// Matches every pair (ids into `features.images`, first id smaller) on
// `threads` threads into features->pairs (replaced, in the order of `pairs`;
// pairs without matches are kept, empty). Throws std::invalid_argument for
// a pair naming an unknown image or descriptors that are not 128-d.
void MatchPairs(const MatchingOptions& options, const std::vector<std::pair<image_t, image_t>>& pairs,
                int threads, FeatureMatches* features, const ProgressCallback& progress = nullptr);

}  // namespace mvg
