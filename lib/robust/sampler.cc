#include "lib/robust/sampler.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace mvg {
namespace {

uint64_t SplitMix64(uint64_t* state) {
  uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

inline uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

void RandomEngine::Seed(uint64_t seed) {
  uint64_t state = seed;
  for (uint64_t& s : s_) s = SplitMix64(&state);
}

uint64_t RandomEngine::Next() {
  const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

uint64_t RandomEngine::Bounded(uint64_t bound) {
  __uint128_t m = static_cast<__uint128_t>(Next()) * bound;
  uint64_t low = static_cast<uint64_t>(m);
  if (low < bound) {
    const uint64_t threshold = -bound % bound;
    while (low < threshold) {
      m = static_cast<__uint128_t>(Next()) * bound;
      low = static_cast<uint64_t>(m);
    }
  }
  return static_cast<uint64_t>(m >> 64);
}

uint64_t MixSeed(uint64_t seed, uint64_t item) {
  uint64_t state = seed ^ (item * 0xd1b54a32d192ed03ULL);
  return SplitMix64(&state);
}

void Sampler::InitializeRandom(size_t num_data, size_t sample_size, uint64_t seed) {
  if (sample_size == 0 || num_data < sample_size) {
    throw std::invalid_argument("Sampler: need num_data >= sample_size > 0, got num_data=" +
                                std::to_string(num_data) +
                                " sample_size=" + std::to_string(sample_size));
  }
  engine_.Seed(seed);
  num_data_ = num_data;
  sample_size_ = sample_size;
  prosac_ = false;
  pool_.resize(num_data);
  std::iota(pool_.begin(), pool_.end(), size_t{0});
}

void Sampler::InitializeProsac(size_t num_data, size_t sample_size, uint64_t seed,
                               const std::vector<double>& scores, size_t max_num_trials) {
  if (scores.size() != num_data) {
    throw std::invalid_argument("Sampler: " + std::to_string(scores.size()) + " scores for " +
                                std::to_string(num_data) + " items");
  }
  InitializeRandom(num_data, sample_size, seed);
  prosac_ = true;
  order_.resize(num_data);
  std::iota(order_.begin(), order_.end(), size_t{0});
  std::stable_sort(order_.begin(), order_.end(),
                   [&](size_t a, size_t b) { return scores[a] > scores[b]; });
  // pool_ holds ranks; Sample maps them through order_. Swaps stay inside
  // the current prefix, so pool_[0, n) is always a permutation of ranks
  // [0, n) and pool_[n] == n when the prefix grows.
  position_ = pool_;
  t_ = 0;
  n_ = sample_size;
  // T_n = T_N * prod_{i<m} (n - i) / (N - i) for n = m.
  T_n_ = static_cast<double>(std::max<size_t>(max_num_trials, 1));
  for (size_t i = 0; i < sample_size; ++i) {
    T_n_ *= static_cast<double>(n_ - i) / static_cast<double>(num_data - i);
  }
  T_n_prime_ = 1;
}

void Sampler::SampleFromPrefix(size_t range, size_t k, size_t* out) {
  // Partial Fisher-Yates on pool_[0, range): the pool stays a permutation of
  // the same prefix, so later draws remain uniform.
  for (size_t i = 0; i < k; ++i) {
    const size_t j = i + engine_.Bounded(range - i);
    std::swap(pool_[i], pool_[j]);
    if (prosac_) {
      position_[pool_[i]] = i;
      position_[pool_[j]] = j;
    }
    out[i] = pool_[i];
  }
}

void Sampler::Sample(std::vector<size_t>* indices) {
  size_t* out = indices->data();
  if (!prosac_) {
    SampleFromPrefix(num_data_, sample_size_, out);
    return;
  }
  ++t_;
  if (static_cast<double>(t_) > T_n_prime_ && n_ < num_data_) {
    const double T_n_next = T_n_ * static_cast<double>(n_ + 1) /
                            static_cast<double>(n_ + 1 - sample_size_);
    T_n_prime_ += std::ceil(T_n_next - T_n_);
    T_n_ = T_n_next;
    ++n_;
  }
  if (n_ < num_data_ && T_n_prime_ >= static_cast<double>(t_)) {
    // The newest item n-1 plus m-1 from the first n-1: move rank n-1 to the
    // end of the prefix so that pool_[0, n-1) holds exactly ranks [0, n-1).
    const size_t p = position_[n_ - 1];
    const size_t last = n_ - 1;
    std::swap(pool_[p], pool_[last]);
    position_[pool_[p]] = p;
    position_[pool_[last]] = last;
    SampleFromPrefix(n_ - 1, sample_size_ - 1, out);
    out[sample_size_ - 1] = n_ - 1;
  } else {
    SampleFromPrefix(n_, sample_size_, out);
  }
  for (size_t i = 0; i < sample_size_; ++i) out[i] = order_[out[i]];
}

}  // namespace mvg
