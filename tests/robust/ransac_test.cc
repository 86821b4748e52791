#include "lib/robust/ransac.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <set>

#include "lib/geometry/rigid3d.h"
#include "lib/geometry/rotation.h"
#include "lib/robust/sampler.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

// y = a x + b from two points (minimal) or least squares (local).
struct LineEstimator {
  using X_t = double;
  using Y_t = double;
  using M_t = Eigen::Vector2d;
  static constexpr int kMinNumSamples = 2;
  int* num_estimates = nullptr;
  void Estimate(const std::vector<double>& X, const std::vector<double>& Y,
                std::vector<M_t>* models) {
    if (num_estimates) ++*num_estimates;
    models->clear();
    Eigen::MatrixXd A(X.size(), 2);
    Eigen::VectorXd b(X.size());
    for (size_t i = 0; i < X.size(); ++i) {
      A(i, 0) = X[i];
      A(i, 1) = 1;
      b(i) = Y[i];
    }
    if (X.size() == 2 && std::abs(X[0] - X[1]) < 1e-12) return;  // Degenerate.
    models->push_back(A.colPivHouseholderQr().solve(b));
  }
  void Residuals(const std::vector<double>& X, const std::vector<double>& Y, const M_t& m,
                 std::vector<double>* residuals) {
    residuals->resize(X.size());
    for (size_t i = 0; i < X.size(); ++i) {
      const double r = Y[i] - (m[0] * X[i] + m[1]);
      (*residuals)[i] = r * r;
    }
  }
};

// The project's Umeyama (EstimateSim3d) as an estimator.
struct Sim3dEstimator {
  using X_t = Eigen::Vector3d;
  using Y_t = Eigen::Vector3d;
  using M_t = Sim3d;
  static constexpr int kMinNumSamples = 3;
  void Estimate(const std::vector<X_t>& X, const std::vector<Y_t>& Y, std::vector<M_t>* models) {
    models->clear();
    Eigen::Matrix3Xd a(3, X.size()), b(3, Y.size());
    for (size_t i = 0; i < X.size(); ++i) {
      a.col(i) = X[i];
      b.col(i) = Y[i];
    }
    Sim3d b_from_a;
    if (EstimateSim3d(a, b, &b_from_a)) models->push_back(b_from_a);
  }
  void Residuals(const std::vector<X_t>& X, const std::vector<Y_t>& Y, const M_t& m,
                 std::vector<double>* residuals) {
    residuals->resize(X.size());
    for (size_t i = 0; i < X.size(); ++i) (*residuals)[i] = (m * X[i] - Y[i]).squaredNorm();
  }
};

TEST(RansacNumTrials, ExactFormula) {
  // w = 0.5, k = 5, p = 0.99: log(0.01) / log(1 - 1/32) = 145.06 -> 146.
  EXPECT_EQ(RansacNumTrials(500, 1000, 5, 0.99, 0, 100000), 146u);
  // w = 1: one trial, but never fewer than min.
  EXPECT_EQ(RansacNumTrials(10, 10, 3, 0.99, 0, 1000), 1u);
  EXPECT_EQ(RansacNumTrials(10, 10, 3, 0.99, 20, 1000), 20u);
  // No inliers or a tiny ratio: the cap.
  EXPECT_EQ(RansacNumTrials(0, 1000, 5, 0.99, 0, 777), 777u);
  EXPECT_EQ(RansacNumTrials(1, 100000, 7, 0.9999, 0, 5000), 5000u);
}

TEST(RansacOptions, CheckRejectsBadValues) {
  RansacOptions options;
  EXPECT_THROW(options.Check(), std::invalid_argument);  // max_error = 0.
  options.max_error = 1;
  EXPECT_NO_THROW(options.Check());
  options.confidence = 1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options.confidence = 0.99;
  options.max_num_trials = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

TEST(Sampler, RandomSamplesAreDistinctAndUniform) {
  Sampler sampler;
  sampler.InitializeRandom(10, 3, 42);
  std::vector<size_t> sample(3);
  std::vector<int> counts(10, 0);
  for (int t = 0; t < 30000; ++t) {
    sampler.Sample(&sample);
    std::set<size_t> unique(sample.begin(), sample.end());
    ASSERT_EQ(unique.size(), 3u);
    for (size_t i : sample) {
      ASSERT_LT(i, 10u);
      ++counts[i];
    }
  }
  for (int c : counts) EXPECT_NEAR(c, 9000, 400);
  EXPECT_THROW(sampler.InitializeRandom(2, 3, 0), std::invalid_argument);
}

TEST(Sampler, SameSeedSameSamples) {
  Sampler a, b;
  a.InitializeRandom(100, 5, 7);
  b.InitializeRandom(100, 5, 7);
  std::vector<size_t> sa(5), sb(5);
  for (int t = 0; t < 100; ++t) {
    a.Sample(&sa);
    b.Sample(&sb);
    ASSERT_EQ(sa, sb);
  }
  EXPECT_NE(MixSeed(1, 2), MixSeed(1, 3));
}

TEST(Sampler, ProsacStartsWithBestAndBecomesUniform) {
  const size_t n = 50;
  std::vector<double> scores(n);
  for (size_t i = 0; i < n; ++i) scores[i] = static_cast<double>((i * 17) % n);  // A permutation.
  Sampler sampler;
  sampler.InitializeProsac(n, 4, 3, scores, 1000);
  std::vector<size_t> sample(4);
  // The first sample is the 4 best-scored items.
  sampler.Sample(&sample);
  std::set<double> first;
  for (size_t i : sample) first.insert(scores[i]);
  EXPECT_EQ(first, (std::set<double>{49, 48, 47, 46}));
  // Early samples stay among the top ranks; every sample stays distinct.
  std::vector<int> counts(n, 0);
  for (int t = 0; t < 20000; ++t) {
    sampler.Sample(&sample);
    std::set<size_t> unique(sample.begin(), sample.end());
    ASSERT_EQ(unique.size(), 4u) << "trial " << t;
    for (size_t i : sample) ++counts[i];
  }
  // Eventually every item is drawn.
  for (size_t i = 0; i < n; ++i) EXPECT_GT(counts[i], 0) << i;
}

TEST(LoRansac, LineWithOutliers) {
  auto rng = test::TestRng();
  const double a = 2.5, b = -1;
  std::vector<double> X, Y;
  std::vector<char> truth;
  for (int i = 0; i < 400; ++i) {
    const double x = test::Uniform(rng, -10, 10);
    const bool inlier = i % 10 < 4;  // 60% outliers.
    X.push_back(x);
    Y.push_back(inlier ? a * x + b + test::Uniform(rng, -0.05, 0.05) : test::Uniform(rng, -40, 40));
    truth.push_back(inlier);
  }
  RansacOptions options;
  options.max_error = 0.1;
  options.confidence = 0.999;
  int num_estimates = 0;
  LoRansac<LineEstimator> ransac(options, LineEstimator{&num_estimates});
  const auto report = ransac.Estimate(X, Y);
  ASSERT_TRUE(report.success);
  EXPECT_NEAR(report.model[0], a, 0.01);
  EXPECT_NEAR(report.model[1], b, 0.02);
  size_t missed = 0, wrong = 0;
  for (size_t i = 0; i < X.size(); ++i) {
    if (truth[i] && !report.inlier_mask[i]) ++missed;
    // An outlier can land within 0.1 of the line by chance: 0.2 / 80 of them.
    if (!truth[i] && report.inlier_mask[i]) ++wrong;
  }
  EXPECT_EQ(missed, 0u);
  EXPECT_LE(wrong, 5u);
  EXPECT_GE(report.support.num_inliers, 160u);
  // Adaptive stopping: w ~ 0.4, k = 2, p = 0.999 gives ~40 trials.
  EXPECT_LE(report.num_trials, RansacNumTrials(155, 400, 2, 0.999, 0, 10000));
  EXPECT_GE(report.num_trials, 10u);
}

TEST(LoRansac, SameSeedSameReportDifferentSeedStillCorrect) {
  auto rng = test::TestRng();
  std::vector<double> X, Y;
  for (int i = 0; i < 200; ++i) {
    const double x = test::Uniform(rng, -1, 1);
    X.push_back(x);
    Y.push_back(i % 2 ? 3 * x + test::Uniform(rng, -0.01, 0.01) : test::Uniform(rng, -5, 5));
  }
  RansacOptions options;
  options.max_error = 0.02;
  options.random_seed = 11;
  const auto r1 = LoRansac<LineEstimator>(options).Estimate(X, Y);
  const auto r2 = LoRansac<LineEstimator>(options).Estimate(X, Y);
  EXPECT_EQ(r1.num_trials, r2.num_trials);
  EXPECT_EQ(r1.inlier_mask, r2.inlier_mask);
  EXPECT_EQ(r1.model, r2.model);
  options.random_seed = 12;
  const auto r3 = LoRansac<LineEstimator>(options).Estimate(X, Y);
  EXPECT_NEAR(r3.model[0], 3, 0.01);
}

TEST(LoRansac, TooFewDataOrNoModelIsUnsuccessful) {
  RansacOptions options;
  options.max_error = 1;
  LoRansac<LineEstimator> ransac(options);
  EXPECT_FALSE(ransac.Estimate({1.0}, {2.0}).success);
  // All x equal: every minimal sample is degenerate.
  const auto report = ransac.Estimate({1, 1, 1, 1}, {1, 2, 3, 4});
  EXPECT_FALSE(report.success);
  EXPECT_EQ(report.num_trials, static_cast<size_t>(options.max_num_trials));
  EXPECT_THROW(ransac.Estimate({1, 2}, {1}), std::invalid_argument);
}

TEST(LoRansac, Sim3dWithProsacAndScores) {
  auto rng = test::TestRng();
  const Sim3d b_from_a(1.7, test::RandomRotation(rng), Eigen::Vector3d(1, -2, 0.5));
  std::vector<Eigen::Vector3d> X, Y;
  std::vector<double> scores;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d xa = test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1});
    const bool inlier = i % 10 < 3;  // 70% outliers.
    X.push_back(xa);
    Y.push_back(inlier ? Eigen::Vector3d(b_from_a * xa + 0.001 * Eigen::Vector3d::Random())
                       : Eigen::Vector3d(3 * Eigen::Vector3d::Random()));
    // Scores that mostly rank inliers first, as match quality does.
    scores.push_back((inlier ? 1.0 : 0.0) + test::Uniform(rng, 0, 0.8));
  }
  RansacOptions options;
  options.max_error = 0.01;
  const auto uniform = LoRansac<Sim3dEstimator>(options).Estimate(X, Y);
  const auto prosac = LoRansac<Sim3dEstimator>(options).Estimate(X, Y, &scores);
  for (const auto* report : {&uniform, &prosac}) {
    ASSERT_TRUE(report->success);
    EXPECT_NEAR(report->model.scale, 1.7, 1e-3);
    EXPECT_LT(RotationErrorDeg(report->model.rotation, b_from_a.rotation), 0.1);
    EXPECT_EQ(report->support.num_inliers, 90u);
  }
  // On well-ranked data PROSAC's first sample is the three best-scored
  // items, all inliers here, so one trial suffices.
  options.max_num_trials = 1;
  const auto one_trial = LoRansac<Sim3dEstimator>(options).Estimate(X, Y, &scores);
  EXPECT_TRUE(one_trial.success);
  EXPECT_EQ(one_trial.support.num_inliers, 90u);
}

}  // namespace
}  // namespace mvg
