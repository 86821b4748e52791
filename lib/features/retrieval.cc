#include "lib/features/retrieval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

namespace mvg {
namespace {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Rows per work item of the assignment loops: fixed, so that the blocks (and
// with them every floating-point result) do not depend on the thread count.
constexpr size_t kChunkRows = 4096;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The descriptor dim shared by every image with descriptors; 0 with an error
// when they disagree or none has any.
uint32_t CommonDescriptorDim(const FeatureMatches& features, size_t* num_descriptors, std::string* error) {
  uint32_t dim = 0;
  *num_descriptors = 0;
  for (const auto& [id, image] : features.images) {
    if (image.keypoints.empty() || image.descriptor_dim == 0) continue;
    if (dim != 0 && image.descriptor_dim != dim) {
      *error = "retrieval: image " + std::to_string(id) + " (" + image.name + ") has " +
               std::to_string(image.descriptor_dim) + "-byte descriptors, others " + std::to_string(dim);
      return 0;
    }
    dim = image.descriptor_dim;
    *num_descriptors += image.keypoints.size();
  }
  if (dim == 0) *error = "retrieval: no image has descriptors (a keypoints file with descriptors is needed)";
  return dim;
}

// Descriptor rows as floats in [0, 1].
RowMatrixXf ToFloat(const uint8_t* descriptors, size_t num, uint32_t dim) {
  RowMatrixXf rows(num, dim);
  for (size_t i = 0; i < num * dim; ++i) rows.data()[i] = descriptors[i] * (1.0f / 255.0f);
  return rows;
}

// Nearest centre of each row of `rows` (ties to the lower index) and its
// squared distance: |x|^2 + |c|^2 - 2 x.c through one matrix product.
void AssignRows(const RowMatrixXf& rows, const RowMatrixXf& centres, const Eigen::VectorXf& centre_norms,
                int* assignment, float* distance) {
  const Eigen::MatrixXf dots = rows * centres.transpose();
  for (Eigen::Index r = 0; r < rows.rows(); ++r) {
    int best = 0;
    float best_value = std::numeric_limits<float>::infinity();
    for (Eigen::Index k = 0; k < centres.rows(); ++k) {
      const float value = centre_norms[k] - 2.0f * dots(r, k);
      if (value < best_value) {
        best_value = value;
        best = static_cast<int>(k);
      }
    }
    assignment[r] = best;
    if (distance) distance[r] = std::max(0.0f, best_value + rows.row(r).squaredNorm());
  }
}

// Assigns every row of `samples` in fixed chunks, in parallel.
void AssignAll(const RowMatrixXf& samples, const RowMatrixXf& centres, int num_threads,
               std::vector<int>* assignment, std::vector<float>* distance) {
  const Eigen::VectorXf centre_norms = centres.rowwise().squaredNorm();
  const size_t n = samples.rows();
  assignment->resize(n);
  if (distance) distance->resize(n);
  const size_t num_chunks = (n + kChunkRows - 1) / kChunkRows;
  ParallelFor(num_chunks, num_threads, [&](size_t c) {
    const size_t begin = c * kChunkRows;
    const size_t rows = std::min(kChunkRows, n - begin);
    const RowMatrixXf block = samples.middleRows(begin, rows);
    AssignRows(block, centres, centre_norms, assignment->data() + begin,
               distance ? distance->data() + begin : nullptr);
  });
}

// Squared distances of every sample to one centre, in parallel.
void DistancesTo(const RowMatrixXf& samples, const Eigen::RowVectorXf& centre, int num_threads,
                 std::vector<float>* distance) {
  distance->resize(samples.rows());
  const size_t n = samples.rows();
  const size_t num_chunks = (n + kChunkRows - 1) / kChunkRows;
  ParallelFor(num_chunks, num_threads, [&](size_t c) {
    const size_t end = std::min(n, (c + 1) * kChunkRows);
    for (size_t i = c * kChunkRows; i < end; ++i) {
      (*distance)[i] = (samples.row(i) - centre).squaredNorm();
    }
  });
}

// Seeded sample without replacement of `m` of `n` indices (partial
// Fisher-Yates), sorted.
std::vector<size_t> SampleIndices(size_t n, size_t m, std::mt19937_64* rng) {
  std::vector<size_t> indices(n);
  std::iota(indices.begin(), indices.end(), size_t{0});
  if (m < n) {
    for (size_t i = 0; i < m; ++i) {
      const size_t j = i + (*rng)() % (n - i);
      std::swap(indices[i], indices[j]);
    }
    indices.resize(m);
    std::sort(indices.begin(), indices.end());
  }
  return indices;
}

// k-means++ seeding (Arthur & Vassilvitskii, SODA 2007): each next centre is
// a sample drawn with probability proportional to its squared distance to
// the nearest centre so far.
RowMatrixXf SeedCentres(const RowMatrixXf& samples, int k, int num_threads, std::mt19937_64* rng) {
  const size_t n = samples.rows();
  RowMatrixXf centres(k, samples.cols());
  centres.row(0) = samples.row((*rng)() % n);
  std::vector<float> nearest;
  DistancesTo(samples, centres.row(0), num_threads, &nearest);
  std::vector<float> to_new;
  for (int c = 1; c < k; ++c) {
    double total = 0;
    for (float d : nearest) total += d;
    size_t chosen = n - 1;
    if (total > 0) {
      const double target = std::uniform_real_distribution<double>(0, total)(*rng);
      double running = 0;
      for (size_t i = 0; i < n; ++i) {
        running += nearest[i];
        if (running > target) {
          chosen = i;
          break;
        }
      }
    } else {
      chosen = (*rng)() % n;  // Every sample is already a centre: duplicates.
    }
    centres.row(c) = samples.row(chosen);
    DistancesTo(samples, centres.row(c), num_threads, &to_new);
    for (size_t i = 0; i < n; ++i) nearest[i] = std::min(nearest[i], to_new[i]);
  }
  return centres;
}

// Lloyd iterations. Centre sums in double, in sample order; an empty centre
// moves to the sample farthest from its own centre (lowest index on ties).
int RefineCentres(const RowMatrixXf& samples, int max_iterations, int num_threads, RowMatrixXf* centres) {
  const int k = centres->rows();
  const int dim = centres->cols();
  std::vector<int> assignment, previous;
  std::vector<float> distance;
  int iteration = 0;
  for (; iteration < max_iterations; ++iteration) {
    AssignAll(samples, *centres, num_threads, &assignment, &distance);
    if (assignment == previous) break;
    Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(k, dim);
    std::vector<size_t> counts(k, 0);
    for (size_t i = 0; i < assignment.size(); ++i) {
      sums.row(assignment[i]) += samples.row(i).cast<double>();
      ++counts[assignment[i]];
    }
    for (int c = 0; c < k; ++c) {
      if (counts[c] > 0) {
        centres->row(c) = (sums.row(c) / static_cast<double>(counts[c])).cast<float>();
      } else {
        const size_t farthest = std::max_element(distance.begin(), distance.end()) - distance.begin();
        centres->row(c) = samples.row(farthest);
        distance[farthest] = 0;
      }
    }
    previous.swap(assignment);
  }
  return iteration;
}

}  // namespace

void RetrievalOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("RetrievalOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (num_neighbors < 1) fail("num_neighbors must be >= 1", num_neighbors);
  if (query_expansion < 0) fail("query_expansion must be >= 0", query_expansion);
  if (num_words < 1 || num_words > 4096) fail("num_words must be in [1, 4096]", num_words);
  if (max_training_descriptors < 1) fail("max_training_descriptors must be >= 1", max_training_descriptors);
  if (max_training_descriptors < num_words) {
    fail("max_training_descriptors must be >= num_words", max_training_descriptors);
  }
  if (kmeans_iterations < 0) fail("kmeans_iterations must be >= 0", kmeans_iterations);
  if (num_threads < 0) fail("num_threads must be >= 0", num_threads);
}

bool TrainVocabulary(const FeatureMatches& features, const RetrievalOptions& options, Vocabulary* vocabulary,
                     std::string* error, RetrievalStats* stats) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  size_t total = 0;
  const uint32_t dim = CommonDescriptorDim(features, &total, error);
  if (dim == 0) return false;
  if (total < static_cast<size_t>(options.num_words)) {
    *error = "retrieval: " + std::to_string(total) + " descriptors in all, fewer than the " +
             std::to_string(options.num_words) + " vocabulary words";
    return false;
  }

  // Global descriptor index -> (image, row) through the images in id order.
  std::mt19937_64 rng(options.seed);
  const std::vector<size_t> chosen =
      SampleIndices(total, std::min<size_t>(total, options.max_training_descriptors), &rng);
  RowMatrixXf samples(chosen.size(), dim);
  size_t next = 0, offset = 0;
  for (const auto& [id, image] : features.images) {
    if (image.keypoints.empty() || image.descriptor_dim == 0) continue;
    const size_t count = image.keypoints.size();
    for (; next < chosen.size() && chosen[next] < offset + count; ++next) {
      const uint8_t* row = image.descriptors.data() + (chosen[next] - offset) * dim;
      for (uint32_t d = 0; d < dim; ++d) samples(next, d) = row[d] * (1.0f / 255.0f);
    }
    offset += count;
  }

  vocabulary->centres = SeedCentres(samples, options.num_words, options.num_threads, &rng);
  const int iterations =
      RefineCentres(samples, options.kmeans_iterations, options.num_threads, &vocabulary->centres);
  if (stats) {
    stats->num_descriptors = total;
    stats->num_training_descriptors = chosen.size();
    stats->kmeans_iterations_run = iterations;
    stats->train_time_s = SecondsSince(start);
  }
  return true;
}

Eigen::VectorXf EncodeVlad(const Vocabulary& vocabulary, const uint8_t* descriptors, size_t num) {
  const RowMatrixXf& centres = vocabulary.centres;
  const int k = centres.rows();
  const int dim = centres.cols();
  RowMatrixXf vlad = RowMatrixXf::Zero(k, dim);
  if (num > 0) {
    const Eigen::VectorXf centre_norms = centres.rowwise().squaredNorm();
    std::vector<int> assignment(std::min(num, kChunkRows));
    for (size_t begin = 0; begin < num; begin += kChunkRows) {
      const size_t rows = std::min(kChunkRows, num - begin);
      const RowMatrixXf block = ToFloat(descriptors + begin * dim, rows, dim);
      AssignRows(block, centres, centre_norms, assignment.data(), nullptr);
      for (size_t r = 0; r < rows; ++r) vlad.row(assignment[r]) += block.row(r) - centres.row(assignment[r]);
    }
  }
  // Power normalization, then intra-normalization, then global L2.
  vlad = vlad.unaryExpr([](float v) { return std::copysign(std::sqrt(std::abs(v)), v); });
  for (int c = 0; c < k; ++c) {
    const float norm = vlad.row(c).norm();
    if (norm > 0) vlad.row(c) /= norm;
  }
  Eigen::VectorXf vector = Eigen::Map<Eigen::VectorXf>(vlad.data(), vlad.size());
  const float norm = vector.norm();
  if (norm > 0) vector /= norm;
  return vector;
}

bool RetrievePairs(const FeatureMatches& features, const RetrievalOptions& options,
                   std::vector<std::pair<image_t, image_t>>* pairs, std::string* error, RetrievalStats* stats,
                   const ProgressCallback& progress) {
  pairs->clear();
  RetrievalStats local_stats;
  Vocabulary vocabulary;
  if (!TrainVocabulary(features, options, &vocabulary, error, &local_stats)) return false;

  // Encode every image with descriptors, in id order.
  auto start = std::chrono::steady_clock::now();
  std::vector<const ImageKeypoints*> images;
  for (const auto& [id, image] : features.images) {
    if (!image.keypoints.empty() && image.descriptor_dim > 0) images.push_back(&image);
  }
  const size_t n = images.size();
  RowMatrixXf vectors(n, vocabulary.centres.size());
  ParallelFor(
      n, options.num_threads,
      [&](size_t i) {
        vectors.row(i) = EncodeVlad(vocabulary, images[i]->descriptors.data(), images[i]->keypoints.size());
      },
      progress);
  local_stats.num_images = n;
  local_stats.encode_time_s = SecondsSince(start);

  // Top K of each image by cosine similarity (ties to the lower id), after
  // the query expansion.
  start = std::chrono::steady_clock::now();
  const size_t k = std::min<size_t>(options.num_neighbors, n > 0 ? n - 1 : 0);
  const size_t m = std::min<size_t>(options.query_expansion, n > 0 ? n - 1 : 0);
  auto most_similar = [&](const RowMatrixXf& by, size_t i, size_t count) {
    const Eigen::VectorXf similarity = by * by.row(i).transpose();
    std::vector<size_t> others;
    others.reserve(n - 1);
    for (size_t j = 0; j < n; ++j) {
      if (j != i) others.push_back(j);
    }
    std::partial_sort(others.begin(), others.begin() + count, others.end(), [&](size_t a, size_t b) {
      return similarity[a] != similarity[b] ? similarity[a] > similarity[b] : a < b;
    });
    others.resize(count);
    return others;
  };
  if (m > 0) {
    std::vector<std::vector<size_t>> top(n);
    ParallelFor(n, options.num_threads, [&](size_t i) { top[i] = most_similar(vectors, i, m); });
    RowMatrixXf expanded = vectors;
    ParallelFor(n, options.num_threads, [&](size_t i) {
      for (size_t j : top[i]) {
        // Only a reciprocal neighbour (i is in j's top m too), weighted by
        // its similarity: an unrelated image that happens to rank high
        // rarely ranks i high as well.
        if (std::find(top[j].begin(), top[j].end(), i) == top[j].end()) continue;
        expanded.row(i) += std::max(0.0f, vectors.row(i).dot(vectors.row(j))) * vectors.row(j);
      }
      expanded.row(i).normalize();
    });
    vectors.swap(expanded);
  }
  std::vector<std::vector<size_t>> neighbors(n);
  ParallelFor(n, options.num_threads, [&](size_t i) { neighbors[i] = most_similar(vectors, i, k); });
  for (size_t i = 0; i < n; ++i) {
    for (size_t j : neighbors[i]) {
      const image_t a = images[i]->image_id, b = images[j]->image_id;
      pairs->emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(pairs->begin(), pairs->end());
  pairs->erase(std::unique(pairs->begin(), pairs->end()), pairs->end());
  local_stats.rank_time_s = SecondsSince(start);
  if (stats) *stats = local_stats;
  return true;
}

}  // namespace mvg
