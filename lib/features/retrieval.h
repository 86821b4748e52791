// Image retrieval for pair selection: which image pairs are worth matching,
// learned from the images' own descriptors (nothing downloaded).
//
// Global descriptor: VLAD (Jegou et al., "Aggregating local descriptors into
// a compact image representation", CVPR 2010) with the normalizations of
// Arandjelovic & Zisserman, "All about VLAD", CVPR 2013:
//   v_k = sum over the image's descriptors x with nearest centre c_k of (x - c_k),
//   then signed square root per component (power normalization, alpha = 0.5),
//   L2 normalization of each v_k (intra-normalization), and of the whole vector.
// Similarity of two images is the dot product of their vectors (cosine).
// The centres are a k-means vocabulary (k-means++ seeding, Lloyd iterations)
// over a seeded sample of every image's descriptors.
//
// Every step is deterministic for a given seed and independent of the thread
// count: the sample and the seeding come from one seeded generator, each
// descriptor's assignment is computed alone (ties to the lower centre index),
// centre sums are accumulated in a fixed order, and ranking ties go to the
// lower image id.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lib/scene/features.h"
#include "lib/util/thread_pool.h"

namespace mvg {

struct RetrievalOptions {
  // K: each image keeps its K most similar others; the pairs are the union.
  int num_neighbors = 10;
  // Query expansion (Chum et al., "Total Recall", ICCV 2007, weighted by
  // similarity as in Radenovic et al.'s alpha-QE with alpha = 1, over
  // reciprocal neighbours as in Qin et al., CVPR 2011): each image is ranked
  // by its vector plus those of the images among its query_expansion most
  // similar that also have it among theirs, each weighted by its cosine
  // similarity, normalized; 0 ranks by its own vector. Views along a path
  // then reach neighbours that share only part of their view
  // (docs/retrieval.md: recall 0.847 -> 0.976 on the street).
  int query_expansion = 5;
  // Vocabulary size (VLAD centres); the global vector has num_words x
  // descriptor_dim entries.
  int num_words = 64;
  // Descriptors sampled (without replacement, seeded) to train the
  // vocabulary; all of them when there are fewer.
  int max_training_descriptors = 32768;
  // Lloyd iterations after k-means++ seeding (stops early when no
  // assignment changes).
  int kmeans_iterations = 10;
  uint64_t seed = 0;
  int num_threads = 0;  // 0: every core.

  // Throws std::invalid_argument "RetrievalOptions: field must ... (got v)".
  void Check() const;
};

// The vocabulary: num_words x descriptor_dim centres in the descriptor space
// scaled to [0, 1] (uint8 value / 255).
struct Vocabulary {
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> centres;  // Row k is centre k.
};

struct RetrievalStats {
  size_t num_images = 0;            // Images with descriptors (the others get no pairs).
  size_t num_descriptors = 0;       // Over those images.
  size_t num_training_descriptors = 0;
  int kmeans_iterations_run = 0;
  double train_time_s = 0;          // Sampling + k-means.
  double encode_time_s = 0;         // Assignment + VLAD of every image.
  double rank_time_s = 0;           // Similarities and top-K.
};

// k-means vocabulary over a seeded sample of the descriptors of `features`
// (all images must share one descriptor_dim > 0). False with an error when
// there are no descriptors, dims disagree, or there are fewer descriptors
// than options.num_words.
bool TrainVocabulary(const FeatureMatches& features, const RetrievalOptions& options,
                     Vocabulary* vocabulary, std::string* error, RetrievalStats* stats = nullptr);

// The normalized VLAD vector of `descriptors` (num x dim, row-major uint8) on
// `vocabulary`; all zeros for an image without descriptors.
Eigen::VectorXf EncodeVlad(const Vocabulary& vocabulary, const uint8_t* descriptors, size_t num);

// For every image with descriptors, its K most similar other images (by
// VLAD cosine, ties to the lower id); returns the union of those pairs with
// id1 < id2, sorted and without duplicates. Images without descriptors take
// part in no pair. Fewer than two such images: no pairs. False with an error
// as TrainVocabulary.
bool RetrievePairs(const FeatureMatches& features, const RetrievalOptions& options,
                   std::vector<std::pair<image_t, image_t>>* pairs, std::string* error,
                   RetrievalStats* stats = nullptr, const ProgressCallback& progress = nullptr);

}  // namespace mvg
