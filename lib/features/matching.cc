#include "lib/features/matching.h"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <map>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace mvg {
namespace {

constexpr int kDim = 128;
// COLMAP's kDistNorm: a RootSIFT uint8 descriptor has norm ~512.
constexpr double kDotNorm = 1.0 / (512.0 * 512.0);
// Cascade hashing (Cheng et al. 2014): bucket tables of 8 bits and a 128-bit
// code for the Hamming ranking (OpenMVG's values); the candidates re-ranked
// by the exact distance are MatchingOptions::cascade_num_candidates. 12
// tables, not OpenMVG's 6: a query's true nearest neighbour shares no bucket
// with it in any of 6 tables often enough that on the Lund door 6 tables find
// 286286 matches where brute force finds about 298000 (mostly the harder,
// wide-baseline ones) and the model is 0.031 deg from the reference instead
// of 0.010 with 12 tables (298795 matches); matching takes 1.6x as long
// (docs/match.md).
constexpr int kNumBucketTables = 12;
constexpr int kBucketBits = 8;
constexpr int kNumBuckets = 1 << kBucketBits;
constexpr int kCodeWords = 2;  // 128 bits.

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The exact integer dot product of two descriptors. SSE2 (every x86-64):
// bytes widened to 16 bits, and pmaddwd sums adjacent products into 32 bits
// (255 x 255 x 2 fits), about twice as fast as what gcc makes of the loop.
int DotU8(const uint8_t* a, const uint8_t* b) {
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  __m128i sum = _mm_setzero_si128();
  for (int k = 0; k < kDim; k += 16) {
    const __m128i va = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + k));
    const __m128i vb = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + k));
    sum = _mm_add_epi32(sum, _mm_madd_epi16(_mm_unpacklo_epi8(va, zero), _mm_unpacklo_epi8(vb, zero)));
    sum = _mm_add_epi32(sum, _mm_madd_epi16(_mm_unpackhi_epi8(va, zero), _mm_unpackhi_epi8(vb, zero)));
  }
  sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(1, 0, 3, 2)));
  sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_cvtsi128_si32(sum);
#else
  int sum = 0;
  for (int k = 0; k < kDim; ++k) sum += static_cast<int>(a[k]) * static_cast<int>(b[k]);
  return sum;
#endif
}

// The best and second best dot products of one query, whatever the order
// the candidates come in: the same as COLMAP's FindBestMatchesOneWay scanning
// in index order (a tie with the best keeps the smaller index and makes the
// second best equal to the best; a zero dot product never matches).
struct BestTwo {
  int best_index = -1;
  int best = 0;
  int second = 0;
  void Add(int index, int dot) {
    if (dot > best) {
      second = best;
      best = dot;
      best_index = index;
    } else if (dot == best && best_index >= 0) {
      second = dot;
      best_index = std::min(best_index, index);
    } else if (dot > second) {
      second = dot;
    }
  }
};

// COLMAP's tests on the acos distances of the best and second best.
int Accept(const BestTwo& two, const MatchingOptions& options) {
  if (two.best_index < 0) return -1;
  const double best = std::acos(std::min(kDotNorm * two.best, 1.0));
  if (best > options.max_distance) return -1;
  if (options.ratio_test) {
    const double second = std::acos(std::min(kDotNorm * two.second, 1.0));
    if (best >= options.max_ratio * second) return -1;
  }
  return two.best_index;
}

std::vector<FeatureMatch> Combine(const std::vector<int>& best12, const std::vector<int>& best21,
                                  const MatchingOptions& options) {
  std::vector<FeatureMatch> matches;
  for (size_t i1 = 0; i1 < best12.size(); ++i1) {
    const int i2 = best12[i1];
    if (i2 < 0) continue;
    if (options.cross_check && best21[i2] != static_cast<int>(i1)) continue;
    matches.push_back({static_cast<uint32_t>(i1), static_cast<uint32_t>(i2)});
    if (matches.size() >= static_cast<size_t>(options.max_num_matches)) break;
  }
  return matches;
}

RowMatrixXf ToFloat(const ImageKeypoints& image) {
  const size_t n = image.keypoints.size();
  RowMatrixXf out(n, kDim);
  for (size_t i = 0; i < n * kDim; ++i) out.data()[i] = image.descriptors[i];
  return out;
}

std::vector<FeatureMatch> MatchBruteForce(const ImageKeypoints& image1, const ImageKeypoints& image2,
                                          const MatchingOptions& options) {
  const size_t n1 = image1.keypoints.size(), n2 = image2.keypoints.size();
  if (n1 == 0 || n2 == 0) return {};
  const RowMatrixXf d1 = ToFloat(image1), d2 = ToFloat(image2);
  std::vector<BestTwo> rows(n1), cols(n2);
  constexpr size_t kTileRows = 512;
  RowMatrixXf dots;
  for (size_t r0 = 0; r0 < n1; r0 += kTileRows) {
    const size_t num_rows = std::min(kTileRows, n1 - r0);
    // Sums of products of integers below 2^24: exact in float whatever the
    // summation order.
    dots.noalias() = d1.middleRows(r0, num_rows) * d2.transpose();
    for (size_t r = 0; r < num_rows; ++r) {
      const float* row = dots.row(r).data();
      BestTwo& best = rows[r0 + r];
      for (size_t c = 0; c < n2; ++c) {
        const int dot = static_cast<int>(row[c]);
        best.Add(static_cast<int>(c), dot);
        cols[c].Add(static_cast<int>(r0 + r), dot);
      }
    }
  }
  std::vector<int> best12(n1), best21(n2);
  for (size_t i = 0; i < n1; ++i) best12[i] = Accept(rows[i], options);
  for (size_t i = 0; i < n2; ++i) best21[i] = Accept(cols[i], options);
  return Combine(best12, best21, options);
}

}  // namespace

struct CascadeHashIndex {
  const ImageKeypoints* image = nullptr;
  std::vector<uint64_t> codes;           // kCodeWords per descriptor.
  std::vector<uint8_t> bucket_of;        // kNumBucketTables per descriptor.
  // Per table, the descriptors of each bucket: CSR offsets and indices.
  std::array<std::vector<uint32_t>, kNumBucketTables> bucket_start;
  std::array<std::vector<uint32_t>, kNumBucketTables> bucket_members;
};

namespace {

struct HashProjections {
  RowMatrixXf primary;    // (kCodeWords * 64) x kDim.
  RowMatrixXf secondary;  // (kNumBucketTables * kBucketBits) x kDim.
  Eigen::RowVectorXf mean;
};

HashProjections MakeProjections(uint64_t seed, const std::vector<const ImageKeypoints*>& images) {
  HashProjections p;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  p.primary.resize(kCodeWords * 64, kDim);
  p.secondary.resize(kNumBucketTables * kBucketBits, kDim);
  for (Eigen::Index i = 0; i < p.primary.size(); ++i) p.primary.data()[i] = normal(rng);
  for (Eigen::Index i = 0; i < p.secondary.size(); ++i) p.secondary.data()[i] = normal(rng);
  // The mean descriptor over every image, from exact integer sums.
  std::vector<int64_t> sums(kDim, 0);
  int64_t count = 0;
  for (const ImageKeypoints* image : images) {
    const size_t n = image->keypoints.size();
    for (size_t i = 0; i < n; ++i) {
      for (int k = 0; k < kDim; ++k) sums[k] += image->descriptors[i * kDim + k];
    }
    count += static_cast<int64_t>(n);
  }
  p.mean.resize(kDim);
  for (int k = 0; k < kDim; ++k) p.mean[k] = count ? static_cast<float>(static_cast<double>(sums[k]) / count) : 0.0f;
  return p;
}

std::unique_ptr<CascadeHashIndex> BuildIndex(const ImageKeypoints& image, const HashProjections& p) {
  auto index = std::make_unique<CascadeHashIndex>();
  index->image = &image;
  const size_t n = image.keypoints.size();
  RowMatrixXf centred = ToFloat(image);
  centred.rowwise() -= p.mean;
  const RowMatrixXf primary = centred * p.primary.transpose();
  const RowMatrixXf secondary = centred * p.secondary.transpose();
  index->codes.assign(n * kCodeWords, 0);
  index->bucket_of.assign(n * kNumBucketTables, 0);
  for (size_t i = 0; i < n; ++i) {
    for (int b = 0; b < kCodeWords * 64; ++b) {
      if (primary(i, b) > 0) index->codes[i * kCodeWords + b / 64] |= uint64_t{1} << (b % 64);
    }
    for (int t = 0; t < kNumBucketTables; ++t) {
      int bucket = 0;
      for (int b = 0; b < kBucketBits; ++b) {
        if (secondary(i, t * kBucketBits + b) > 0) bucket |= 1 << b;
      }
      index->bucket_of[i * kNumBucketTables + t] = static_cast<uint8_t>(bucket);
    }
  }
  for (int t = 0; t < kNumBucketTables; ++t) {
    std::vector<uint32_t>& start = index->bucket_start[t];
    std::vector<uint32_t>& members = index->bucket_members[t];
    start.assign(kNumBuckets + 1, 0);
    for (size_t i = 0; i < n; ++i) ++start[index->bucket_of[i * kNumBucketTables + t] + 1];
    for (int b = 0; b < kNumBuckets; ++b) start[b + 1] += start[b];
    members.resize(n);
    std::vector<uint32_t> next(start.begin(), start.end() - 1);
    for (size_t i = 0; i < n; ++i) members[next[index->bucket_of[i * kNumBucketTables + t]]++] = static_cast<uint32_t>(i);
  }
  return index;
}

// The codes of `index`'s descriptors in the order of its bucket members,
// table after table (the members of one bucket side by side): a query then
// reads the codes of its buckets' members in sequence, not from all over
// the image's codes. 12 x 16 bytes a descriptor, gathered once per pair
// (about 1% of the pair's work).
std::vector<uint64_t> CodesInBucketOrder(const CascadeHashIndex& index) {
  const size_t n = index.image->keypoints.size();
  std::vector<uint64_t> out(kNumBucketTables * n * kCodeWords);
  uint64_t* next = out.data();
  for (int t = 0; t < kNumBucketTables; ++t) {
    for (uint32_t j : index.bucket_members[t]) {
      for (int w = 0; w < kCodeWords; ++w) *next++ = index.codes[static_cast<size_t>(j) * kCodeWords + w];
    }
  }
  return out;
}

// Scratch space of one query direction, reused over its queries.
struct QueryScratch {
  std::vector<uint32_t> seen_stamp;  // Per target descriptor: last query + 1.
  uint32_t stamp = 0;
  explicit QueryScratch(size_t num_targets) : seen_stamp(num_targets, 0) {}
  // Per member of the query's buckets: its ring (Hamming distance; + 256
  // when an earlier table already gave it) and its index.
  std::vector<uint16_t> ring;
  std::vector<uint32_t> index;
  std::array<uint32_t, kCodeWords * 64 + 1> ring_count{};
  std::vector<uint32_t> chosen;
};

// The cost is the ~900 members of a query's 12 buckets (Lund door: 74 a
// bucket, the buckets being uneven). Each is handled without a branch, its
// code read in sequence (CodesInBucketOrder), and the ~12 chosen among them
// found 8 at a time. A loop over the members with a branch each for a
// repeat and a chosen one, reading codes from all over the image, took 86
// ms per pair of bench/features_bench where this takes 60.
int QueryOne(const CascadeHashIndex& from, size_t i, const CascadeHashIndex& to, const uint64_t* to_codes,
             const MatchingOptions& options, QueryScratch* scratch) {
  const uint64_t* code = &from.codes[i * kCodeWords];
  const uint8_t* buckets = &from.bucket_of[i * kNumBucketTables];
  size_t num_members = 0;
  for (int t = 0; t < kNumBucketTables; ++t) {
    num_members += to.bucket_start[t][buckets[t] + 1] - to.bucket_start[t][buckets[t]];
  }
  if (num_members == 0) return -1;
  // Room for whole blocks of 8 (the padding is beyond every ring).
  const size_t padded = (num_members + 7) / 8 * 8;
  if (scratch->ring.size() < padded) {
    scratch->ring.resize(padded);
    scratch->index.resize(padded);
  }
  uint16_t* ring = scratch->ring.data();
  uint32_t* index = scratch->index.data();
  const uint32_t stamp = ++scratch->stamp;
  uint32_t* seen = scratch->seen_stamp.data();
  uint32_t* ring_count = scratch->ring_count.data();
  std::fill(ring_count, ring_count + scratch->ring_count.size(), 0);
  const size_t n = to.image->keypoints.size();
  size_t k = 0;
  for (int t = 0; t < kNumBucketTables; ++t) {
    const uint32_t* members = to.bucket_members[t].data();
    const uint64_t* table_codes = to_codes + t * n * kCodeWords;
    const uint32_t end = to.bucket_start[t][buckets[t] + 1];
    for (uint32_t m = to.bucket_start[t][buckets[t]]; m < end; ++m, ++k) {
      const uint32_t j = members[m];
      const uint64_t* other = &table_codes[static_cast<size_t>(m) * kCodeWords];
      uint32_t hamming = 0;
      for (int w = 0; w < kCodeWords; ++w) hamming += __builtin_popcountll(code[w] ^ other[w]);
      // Arithmetic, not a branch: a repeat is counted in no ring and is
      // marked beyond every ring.
      const uint32_t repeat = seen[j] == stamp;
      seen[j] = stamp;
      ring[k] = static_cast<uint16_t>(hamming | repeat << 8);
      index[k] = j;
      ring_count[hamming] += 1 - repeat;
    }
  }
  for (; k < padded; ++k) ring[k] = 0xffff;
  // The nearest rings of Hamming distance holding cascade_num_candidates
  // (all of them when there are fewer).
  const size_t num_top = static_cast<size_t>(options.cascade_num_candidates);
  uint32_t max_ring = kCodeWords * 64;
  size_t total = 0;
  for (uint32_t h = 0; h <= kCodeWords * 64; ++h) {
    total += ring_count[h];
    if (total >= num_top) {
      max_ring = h;
      break;
    }
  }
  if (scratch->chosen.size() < num_members) scratch->chosen.resize(num_members);
  uint32_t* chosen = scratch->chosen.data();
  size_t num_chosen = 0;
#if defined(__SSE2__)
  // Rings are below 2^15 or 0xffff: signed 16-bit compares see the padding
  // as -1, so it is compared as unsigned by flipping the sign bit.
  const __m128i flip = _mm_set1_epi16(static_cast<int16_t>(0x8000));
  const __m128i limit = _mm_xor_si128(_mm_set1_epi16(static_cast<int16_t>(max_ring + 1)), flip);
  for (size_t m = 0; m < padded; m += 8) {
    const __m128i rings = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(ring + m)), flip);
    // Two mask bits per 16-bit lane.
    int mask = _mm_movemask_epi8(_mm_cmplt_epi16(rings, limit));
    while (mask != 0) {
      const int lane = __builtin_ctz(mask) / 2;
      chosen[num_chosen++] = index[m + lane];
      mask &= ~(3 << (2 * lane));
    }
  }
#else
  for (size_t m = 0; m < num_members; ++m) {
    if (ring[m] <= max_ring) chosen[num_chosen++] = index[m];
  }
#endif
  // Exact ranking (BestTwo does not depend on the candidates' order).
  BestTwo two;
  const uint8_t* query = &from.image->descriptors[i * kDim];
  for (size_t c = 0; c < num_chosen; ++c) {
    two.Add(static_cast<int>(chosen[c]), DotU8(query, &to.image->descriptors[static_cast<size_t>(chosen[c]) * kDim]));
  }
  return Accept(two, options);
}

std::vector<FeatureMatch> MatchCascade(const CascadeHashIndex& index1, const CascadeHashIndex& index2,
                                       const MatchingOptions& options) {
  const size_t n1 = index1.image->keypoints.size(), n2 = index2.image->keypoints.size();
  if (n1 == 0 || n2 == 0) return {};
  QueryScratch scratch12(n2), scratch21(n1);
  std::vector<int> best12(n1, -1), best21(n2, -1);
  const std::vector<uint64_t> codes2 = CodesInBucketOrder(index2);
  for (size_t i = 0; i < n1; ++i) {
    best12[i] = QueryOne(index1, i, index2, codes2.data(), options, &scratch12);
  }
  if (options.cross_check) {
    // Only the keypoints of image 2 that some keypoint of image 1 chose can
    // pass the cross check: the reverse queries are asked for those alone.
    std::vector<char> needed(n2, 0);
    for (int j : best12) {
      if (j >= 0) needed[j] = 1;
    }
    const std::vector<uint64_t> codes1 = CodesInBucketOrder(index1);
    for (size_t j = 0; j < n2; ++j) {
      if (needed[j]) best21[j] = QueryOne(index2, j, index1, codes1.data(), options, &scratch21);
    }
  }
  return Combine(best12, best21, options);
}

void CheckDescriptors(const ImageKeypoints& image) {
  if (!image.keypoints.empty() && image.descriptor_dim != kDim) {
    throw std::invalid_argument("matching: image " + std::to_string(image.image_id) + " has descriptor_dim " +
                                std::to_string(image.descriptor_dim) + ", not 128");
  }
  if (image.descriptors.size() != image.keypoints.size() * image.descriptor_dim) {
    throw std::invalid_argument("matching: image " + std::to_string(image.image_id) +
                                ": descriptor bytes disagree with the keypoint count");
  }
}

}  // namespace

void MatchingOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("MatchingOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (!(max_ratio > 0 && max_ratio <= 1)) fail("max_ratio must be in (0, 1]", max_ratio);
  if (!(max_distance > 0 && max_distance <= 1.5707963267948966)) fail("max_distance must be in (0, pi/2]", max_distance);
  if (max_num_matches < 1) fail("max_num_matches must be >= 1", max_num_matches);
  if (cascade_num_candidates < 1) fail("cascade_num_candidates must be >= 1", cascade_num_candidates);
}

Matcher::Matcher(const MatchingOptions& options, const std::vector<const ImageKeypoints*>& images, int threads)
    : options_(options), images_(images) {
  options_.Check();
  for (const ImageKeypoints* image : images_) CheckDescriptors(*image);
  if (options_.matcher != MatcherType::kCascadeHash) return;
  const HashProjections projections = MakeProjections(options_.seed, images_);
  indices_.resize(images_.size());
  ParallelFor(images_.size(), threads, [&](size_t i) { indices_[i] = BuildIndex(*images_[i], projections); });
}

Matcher::~Matcher() = default;

std::vector<FeatureMatch> Matcher::Match(size_t i1, size_t i2) const {
  if (options_.matcher == MatcherType::kBruteForce) return MatchBruteForce(*images_[i1], *images_[i2], options_);
  return MatchCascade(*indices_[i1], *indices_[i2], options_);
}

std::vector<FeatureMatch> MatchDescriptors(const ImageKeypoints& image1, const ImageKeypoints& image2,
                                           const MatchingOptions& options) {
  const Matcher matcher(options, {&image1, &image2}, 1);
  return matcher.Match(0, 1);
}

void MatchPairs(const MatchingOptions& options, const std::vector<std::pair<image_t, image_t>>& pairs,
                int threads, FeatureMatches* features, const ProgressCallback& progress) {
  std::vector<const ImageKeypoints*> images;
  std::map<image_t, size_t> slot_of;
  for (const auto& [id, image] : features->images) {
    slot_of[id] = images.size();
    images.push_back(&image);
  }
  for (const auto& [id1, id2] : pairs) {
    if (slot_of.count(id1) == 0 || slot_of.count(id2) == 0 || id1 == id2) {
      throw std::invalid_argument("MatchPairs: pair (" + std::to_string(id1) + ", " + std::to_string(id2) +
                                  ") names an unknown image or the same image twice");
    }
  }
  const Matcher matcher(options, images, threads);
  std::vector<ImagePairMatches> matched(pairs.size());
  ParallelFor(
      pairs.size(), threads,
      [&](size_t p) {
        matched[p].image_id1 = pairs[p].first;
        matched[p].image_id2 = pairs[p].second;
        matched[p].matches = matcher.Match(slot_of.at(pairs[p].first), slot_of.at(pairs[p].second));
      },
      progress);
  features->pairs = std::move(matched);
}

}  // namespace mvg
