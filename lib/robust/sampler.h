// Seeded samplers for RANSAC: uniform random subsets, or PROSAC's
// progressive subsets when per-correspondence quality scores are given.
//
// Both draw `sample_size` distinct indices in [0, num_data) per call, with no
// allocation after Initialize. The generator is a 64-bit SplitMix/xorshift
// with Lemire's bounded draw, so a seed gives the same samples on every
// platform and standard library.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace mvg {

// xoshiro256** seeded through SplitMix64 (Blackman & Vigna 2018).
class RandomEngine {
 public:
  explicit RandomEngine(uint64_t seed = 0) { Seed(seed); }
  void Seed(uint64_t seed);
  uint64_t Next();
  // Uniform integer in [0, bound), bound > 0 (Lemire's multiply-shift with
  // rejection, unbiased).
  uint64_t Bounded(uint64_t bound);
  // Uniform double in [0, 1).
  double Uniform01() { return (Next() >> 11) * 0x1.0p-53; }

 private:
  uint64_t s_[4];
};

// Mixes a base seed with an item id (a pair or image id) so that every item
// of a job gets its own reproducible stream whatever the thread count.
uint64_t MixSeed(uint64_t seed, uint64_t item);

class Sampler {
 public:
  // Uniform sampling of `sample_size` of `num_data` items. Throws
  // std::invalid_argument if num_data < sample_size or sample_size == 0.
  void InitializeRandom(size_t num_data, size_t sample_size, uint64_t seed);
  // PROSAC (Chum & Matas, "Matching with PROSAC", CVPR 2005): items are
  // ordered by descending `scores` (ties by index) and samples are drawn from
  // a growing prefix of that order, following the paper's growth function
  // T'_n with T_N = `max_num_trials`; after enough trials it is uniform.
  // Throws std::invalid_argument if scores.size() != num_data.
  void InitializeProsac(size_t num_data, size_t sample_size, uint64_t seed,
                        const std::vector<double>& scores, size_t max_num_trials);

  // Fills (*indices)[0..sample_size) with distinct indices; `indices` must
  // have size sample_size (no allocation).
  void Sample(std::vector<size_t>* indices);
  bool IsProsac() const { return prosac_; }

 private:
  // k distinct items from the first `range` entries of pool_, into out[0..k).
  void SampleFromPrefix(size_t range, size_t k, size_t* out);

  RandomEngine engine_;
  size_t num_data_ = 0;
  size_t sample_size_ = 0;
  bool prosac_ = false;
  std::vector<size_t> pool_;  // Permutation of [0, num_data); PROSAC order first.
  std::vector<size_t> position_;  // PROSAC: position_[rank] = where rank is in pool_.
  std::vector<size_t> order_;  // PROSAC: order_[rank] = data index.
  // PROSAC state (names from the paper).
  size_t t_ = 0;       // Trials so far.
  size_t n_ = 0;       // Size of the current prefix.
  double T_n_ = 0;     // Expected trials drawing only from the first n.
  double T_n_prime_ = 1;  // The integer growth function T'_n.
};

}  // namespace mvg
