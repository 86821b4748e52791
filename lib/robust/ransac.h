// LO-RANSAC with MSAC scoring.
//
// An Estimator provides (COLMAP's composition):
//   using X_t, Y_t, M_t;                       // data pair and model types
//   static constexpr int kMinNumSamples;       // sample size
//   void Estimate(const std::vector<X_t>& X, const std::vector<Y_t>& Y,
//                 std::vector<M_t>* models);    // clears, then appends solutions
//   void Residuals(const std::vector<X_t>& X, const std::vector<Y_t>& Y,
//                  const M_t& model, std::vector<double>* residuals);  // squared errors
// LoRansac<Estimator, LocalEstimator> draws minimal samples for Estimator and,
// whenever a sample gives a new best model, re-estimates from that model's
// inliers with LocalEstimator (a non-minimal solver on all of them) while the
// score improves (Chum, Matas & Kittler, "Locally optimized RANSAC", DAGM
// 2003). Both estimators must share X_t, Y_t and M_t.
//
// MSAC score (Torr & Zisserman 2000): sum_i min(r_i^2, t^2), lower is better;
// r_i^2 <= t^2 is an inlier, t = options.max_error in the residuals' units.
//
// Stopping (Fischler & Bolles 1981): after a best model with inlier ratio w,
// trials stop at N = ceil(log(1 - confidence) / log(1 - w^k)), k the sample
// size, clamped to [min_num_trials, max_num_trials].
//
// Determinism: the same options (seed included) and data give the same report.
// Nothing is allocated per trial beyond what the estimator itself allocates.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "lib/robust/sampler.h"

namespace mvg {

struct RansacOptions {
  // Inlier threshold on the residual (not squared), in the estimator's units
  // (e.g. normalized image plane for calibrated estimators). Must be > 0.
  double max_error = 0;
  // A result with a smaller inlier ratio is reported as unsuccessful.
  double min_inlier_ratio = 0.1;
  // Probability that at least one sample is outlier-free, in (0, 1).
  double confidence = 0.9999;
  int min_num_trials = 0;
  int max_num_trials = 10000;
  // Iterations of local optimization per new best model; 0 disables it.
  int local_optimization_iterations = 10;
  uint64_t random_seed = 0;

  static RansacOptions WithLocalOptimization(int iterations) {
    RansacOptions options;
    options.local_optimization_iterations = iterations;
    return options;
  }

  // Throws std::invalid_argument naming the first bad field and its value.
  void Check() const {
    auto fail = [](const std::string& what, double value) {
      throw std::invalid_argument("RansacOptions: " + what + " (got " + std::to_string(value) + ")");
    };
    if (!(max_error > 0) || !std::isfinite(max_error)) fail("max_error must be > 0", max_error);
    if (!(min_inlier_ratio >= 0 && min_inlier_ratio <= 1))
      fail("min_inlier_ratio must be in [0, 1]", min_inlier_ratio);
    if (!(confidence > 0 && confidence < 1)) fail("confidence must be in (0, 1)", confidence);
    if (min_num_trials < 0) fail("min_num_trials must be >= 0", min_num_trials);
    if (max_num_trials < 1 || max_num_trials < min_num_trials)
      fail("max_num_trials must be >= max(1, min_num_trials)", max_num_trials);
    if (local_optimization_iterations < 0)
      fail("local_optimization_iterations must be >= 0", local_optimization_iterations);
  }
};

struct RansacSupport {
  size_t num_inliers = 0;
  double score = std::numeric_limits<double>::max();  // MSAC, lower is better.
  bool IsBetterThan(const RansacSupport& other) const { return score < other.score; }
};

template <typename Model>
struct RansacReport {
  bool success = false;
  size_t num_trials = 0;
  RansacSupport support;
  std::vector<char> inlier_mask;  // 1 for inliers of `model`, one per datum.
  Model model{};
};

// The exact adaptive stopping rule above; max_num_trials when no inliers.
inline size_t RansacNumTrials(size_t num_inliers, size_t num_data, size_t sample_size,
                              double confidence, size_t min_num_trials, size_t max_num_trials) {
  size_t num_trials = max_num_trials;
  if (num_data > 0 && num_inliers > 0) {
    const double inlier_ratio = static_cast<double>(num_inliers) / static_cast<double>(num_data);
    const double p_good_sample = std::pow(inlier_ratio, static_cast<double>(sample_size));
    if (p_good_sample >= 1) {
      num_trials = 1;
    } else {
      const double denom = std::log1p(-p_good_sample);
      if (denom < 0) {
        const double n = std::ceil(std::log1p(-confidence) / denom);
        if (n < static_cast<double>(max_num_trials)) num_trials = static_cast<size_t>(n);
      }
    }
  }
  return std::clamp(num_trials, std::max<size_t>(min_num_trials, 1), max_num_trials);
}

namespace ransac_internal {
// Detects an optional estimator member
//   double Score(X, Y, model, max_residual, score_to_beat, size_t* num_inliers)
// returning the MSAC score, or any value >= score_to_beat as soon as the
// partial sum reaches it (the sum only grows, so the model cannot win).
template <typename E, typename = void>
struct HasScore : std::false_type {};
template <typename E>
struct HasScore<E, std::void_t<decltype(std::declval<E&>().Score(
                       std::declval<const std::vector<typename E::X_t>&>(),
                       std::declval<const std::vector<typename E::Y_t>&>(), std::declval<const typename E::M_t&>(),
                       0.0, 0.0, static_cast<size_t*>(nullptr)))>> : std::true_type {};
}  // namespace ransac_internal

template <typename Estimator, typename LocalEstimator = Estimator>
class LoRansac {
 public:
  using X_t = typename Estimator::X_t;
  using Y_t = typename Estimator::Y_t;
  using M_t = typename Estimator::M_t;
  using Report = RansacReport<M_t>;

  explicit LoRansac(const RansacOptions& options, Estimator estimator = Estimator(),
                    LocalEstimator local_estimator = LocalEstimator())
      : options_(options), estimator_(std::move(estimator)),
        local_estimator_(std::move(local_estimator)) {
    options_.Check();
  }

  // Robustly fits a model to the pairs (X[i], Y[i]). With `scores` (one per
  // datum, higher is more likely an inlier) samples are drawn by PROSAC.
  // Unsuccessful (success = false) when there are fewer data than a sample,
  // no sample gave a model, or the best inlier ratio is below
  // min_inlier_ratio; model and mask then hold the best found, if any.
  // Throws std::invalid_argument if X and Y (or scores) differ in size.
  Report Estimate(const std::vector<X_t>& X, const std::vector<Y_t>& Y,
                  const std::vector<double>* scores = nullptr) {
    if (X.size() != Y.size()) {
      throw std::invalid_argument("LoRansac: " + std::to_string(X.size()) + " X but " +
                                  std::to_string(Y.size()) + " Y");
    }
    Report report;
    const size_t num_data = X.size();
    const size_t k = Estimator::kMinNumSamples;
    if (num_data < k) return report;

    const double max_residual = options_.max_error * options_.max_error;
    Sampler sampler;
    if (scores != nullptr) {
      sampler.InitializeProsac(num_data, k, options_.random_seed, *scores,
                               static_cast<size_t>(options_.max_num_trials));
    } else {
      sampler.InitializeRandom(num_data, k, options_.random_seed);
    }
    sample_indices_.assign(k, 0);
    X_sample_.resize(k);
    Y_sample_.resize(k);
    residuals_.resize(num_data);
    X_inliers_.reserve(num_data);
    Y_inliers_.reserve(num_data);

    RansacSupport best_support;
    M_t best_model{};
    bool have_model = false;
    const size_t max_trials = static_cast<size_t>(options_.max_num_trials);
    const size_t min_trials = static_cast<size_t>(options_.min_num_trials);
    size_t dynamic_max_trials = max_trials;
    size_t trial = 0;
    for (; trial < max_trials; ++trial) {
      if (trial >= dynamic_max_trials && trial >= min_trials) break;
      sampler.Sample(&sample_indices_);
      for (size_t i = 0; i < k; ++i) {
        X_sample_[i] = X[sample_indices_[i]];
        Y_sample_[i] = Y[sample_indices_[i]];
      }
      estimator_.Estimate(X_sample_, Y_sample_, &models_);
      bool improved = false;
      for (const M_t& model : models_) {
        const RansacSupport support = EvaluateToBeat(X, Y, model, max_residual, best_support.score);
        if (support.IsBetterThan(best_support)) {
          best_support = support;
          best_model = model;
          have_model = true;
          improved = true;
        }
      }
      if (improved) {
        if (options_.local_optimization_iterations > 0) {
          LocalOptimize(X, Y, max_residual, &best_model, &best_support);
        }
        dynamic_max_trials = RansacNumTrials(best_support.num_inliers, num_data, k,
                                             options_.confidence, min_trials, max_trials);
      }
    }
    report.num_trials = trial;
    if (!have_model) return report;
    report.model = best_model;
    report.support = best_support;
    estimator_.Residuals(X, Y, best_model, &residuals_);
    report.inlier_mask.resize(num_data);
    for (size_t i = 0; i < num_data; ++i) report.inlier_mask[i] = residuals_[i] <= max_residual;
    report.success =
        best_support.num_inliers >= k &&
        static_cast<double>(best_support.num_inliers) >=
            options_.min_inlier_ratio * static_cast<double>(num_data);
    return report;
  }

  const RansacOptions& options() const { return options_; }

 private:
  // The support of a minimal-sample model; with an estimator Score, stops
  // early (score >= score_to_beat, i.e. not better) when it cannot win.
  RansacSupport EvaluateToBeat(const std::vector<X_t>& X, const std::vector<Y_t>& Y, const M_t& model,
                               double max_residual, double score_to_beat) {
    if constexpr (ransac_internal::HasScore<Estimator>::value) {
      RansacSupport support;
      support.score = estimator_.Score(X, Y, model, max_residual, score_to_beat, &support.num_inliers);
      return support;
    } else {
      return Evaluate(estimator_, X, Y, model, max_residual);
    }
  }

  template <typename E>
  RansacSupport Evaluate(E& estimator, const std::vector<X_t>& X, const std::vector<Y_t>& Y,
                         const M_t& model, double max_residual) {
    estimator.Residuals(X, Y, model, &residuals_);
    RansacSupport support;
    support.score = 0;
    for (const double r : residuals_) {
      if (r <= max_residual) {
        ++support.num_inliers;
        support.score += r;
      } else {
        support.score += max_residual;
      }
    }
    return support;
  }

  void LocalOptimize(const std::vector<X_t>& X, const std::vector<Y_t>& Y, double max_residual,
                     M_t* best_model, RansacSupport* best_support) {
    for (int iteration = 0; iteration < options_.local_optimization_iterations; ++iteration) {
      estimator_.Residuals(X, Y, *best_model, &residuals_);
      X_inliers_.clear();
      Y_inliers_.clear();
      for (size_t i = 0; i < X.size(); ++i) {
        if (residuals_[i] <= max_residual) {
          X_inliers_.push_back(X[i]);
          Y_inliers_.push_back(Y[i]);
        }
      }
      if (X_inliers_.size() < static_cast<size_t>(LocalEstimator::kMinNumSamples)) return;
      local_estimator_.Estimate(X_inliers_, Y_inliers_, &local_models_);
      bool improved = false;
      for (const M_t& model : local_models_) {
        const RansacSupport support = Evaluate(estimator_, X, Y, model, max_residual);
        if (support.IsBetterThan(*best_support)) {
          *best_support = support;
          *best_model = model;
          improved = true;
        }
      }
      if (!improved) return;
    }
  }

  RansacOptions options_;
  Estimator estimator_;
  LocalEstimator local_estimator_;
  // Buffers reused across trials and calls.
  std::vector<size_t> sample_indices_;
  std::vector<X_t> X_sample_, X_inliers_;
  std::vector<Y_t> Y_sample_, Y_inliers_;
  std::vector<M_t> models_, local_models_;
  std::vector<double> residuals_;
};

}  // namespace mvg
