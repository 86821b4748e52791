// Two-view solvers: F (7/8-point), E (5/8-point), homography, and the
// decompositions, against synthetic ground truth and OpenCV.
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "lib/solvers/essential.h"
#include "lib/solvers/fundamental.h"
#include "lib/solvers/homography.h"
#include "tests/solvers/opencv_util.h"
#include "tests/solvers/synthetic.h"

namespace mvg {
namespace {

using test::kExactTolerance;
using test::ProjectiveDistance;

const Eigen::Matrix3d kK = (Eigen::Matrix3d() << 1000, 0, 640, 0, 1000, 480, 0, 0, 1).finished();

std::vector<Eigen::Vector2d> ToPixels(const std::vector<Eigen::Vector2d>& x) {
  std::vector<Eigen::Vector2d> px;
  for (const auto& p : x) px.push_back((kK * p.homogeneous()).hnormalized());
  return px;
}

Eigen::Matrix3d TrueE(const test::TwoViewProblem& p) {
  return EssentialFromRelativePose(p.cam2_from_cam1);
}

double MinDistance(const std::vector<Eigen::Matrix3d>& Ms, const Eigen::Matrix3d& truth) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& M : Ms) best = std::min(best, ProjectiveDistance(M, truth));
  return best;
}

// Distance in pixels of x2 from the epipolar line F x1.
double EpipolarDistancePx(const Eigen::Matrix3d& F, const Eigen::Vector2d& x1, const Eigen::Vector2d& x2) {
  const Eigen::Vector3d line = F * x1.homogeneous();
  return std::abs(x2.homogeneous().dot(line)) / line.head<2>().norm();
}

// Essential constraints: rank 2 with equal singular values, and the
// epipolar residual of every ray pair.
void ExpectEssential(const Eigen::Matrix3d& E, const test::TwoViewProblem& p, int num_points,
                     double tolerance) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(E);
  const Eigen::Vector3d s = svd.singularValues();
  EXPECT_NEAR(s(0), s(1), tolerance * s(0));
  EXPECT_LT(s(2), tolerance * s(0));
  for (int i = 0; i < num_points; ++i) {
    EXPECT_LT(std::abs(p.rays2[i].dot(E * p.rays1[i])), tolerance * E.norm());
  }
}

TEST(FundamentalMatrix8Point, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 3000;
  int found = 0;
  std::vector<Eigen::Matrix3d> Fs;
  for (int i = 0; i < kInstances; ++i) {
    const int n = (i % 2 == 0) ? 8 : 30;
    const auto p = test::RandomTwoView(rng, n);
    const auto px1 = ToPixels(p.x1), px2 = ToPixels(p.x2);
    const Eigen::Matrix3d F_true = FundamentalFromEssential(TrueE(p), kK, kK);
    ASSERT_EQ(FundamentalMatrix8Point(px1, px2, &Fs), 1);
    const Eigen::Matrix3d& F = Fs[0];
    EXPECT_NEAR(F.norm(), 1.0, 1e-12);
    EXPECT_LT(std::abs(F.determinant()), 1e-12);
    for (int k = 0; k < n; ++k) EXPECT_LT(EpipolarDistancePx(F, px1[k], px2[k]), 1e-6);
    if (ProjectiveDistance(F, F_true) < kExactTolerance) ++found;
  }
  test::PrintRate("FundamentalMatrix8Point exact (8 and 30 points)", found, kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
}

// With noise the linear solution has rank 3; the result must be exactly of
// rank 2 and close to the truth, the error growing with the noise.
TEST(FundamentalMatrix8Point, NoisyDataGivesRankTwo) {
  auto rng = test::TestRng();
  std::vector<Eigen::Matrix3d> Fs;
  double median_error[2];
  const double levels[2] = {0.5, 1.0};
  for (int l = 0; l < 2; ++l) {
    std::vector<double> errors;
    for (int i = 0; i < 500; ++i) {
      const auto p = test::RandomTwoView(rng, 30, levels[l]);
      const auto px1 = ToPixels(p.x1), px2 = ToPixels(p.x2);
      ASSERT_EQ(FundamentalMatrix8Point(px1, px2, &Fs), 1);
      const Eigen::Matrix3d& F = Fs[0];
      EXPECT_NEAR(F.norm(), 1.0, 1e-12);
      EXPECT_LT(std::abs(F.determinant()), 1e-12);
      errors.push_back(ProjectiveDistance(F, FundamentalFromEssential(TrueE(p), kK, kK)));
    }
    median_error[l] = test::Median(errors);
  }
  std::printf("[noise] FundamentalMatrix8Point (30 points) median distance to truth: %.3g at 0.5 px, %.3g at 1 px\n",
              median_error[0], median_error[1]);
  EXPECT_GT(median_error[1] / median_error[0], 1.4);
  EXPECT_LT(median_error[1] / median_error[0], 3.0);
}

TEST(FundamentalMatrix7Point, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 5000;
  int found = 0, total_solutions = 0;
  std::vector<Eigen::Matrix3d> Fs;
  for (int i = 0; i < kInstances; ++i) {
    const auto p = test::RandomTwoView(rng, 7);
    const auto px1 = ToPixels(p.x1), px2 = ToPixels(p.x2);
    const Eigen::Matrix3d F_true = FundamentalFromEssential(TrueE(p), kK, kK);
    const int num = FundamentalMatrix7Point(px1, px2, &Fs);
    ASSERT_GE(num, 1);
    ASSERT_LE(num, 3);
    total_solutions += num;
    for (const auto& F : Fs) {
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(F);
      EXPECT_LT(svd.singularValues()(2), 1e-9 * svd.singularValues()(0));
      for (int k = 0; k < 7; ++k) EXPECT_LT(EpipolarDistancePx(F, px1[k], px2[k]), 1e-6);
    }
    if (MinDistance(Fs, F_true) < kExactTolerance) ++found;
  }
  test::PrintRate("FundamentalMatrix7Point exact", found, kInstances);
  std::printf("[info] FundamentalMatrix7Point mean solutions %.3f\n", double(total_solutions) / kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
}

TEST(FundamentalMatrix, AgreesWithOpenCV) {
  auto rng = test::TestRng();
  std::vector<Eigen::Matrix3d> Fs;
  int compared7 = 0, agreed7 = 0, compared8 = 0, agreed8 = 0;
  for (int i = 0; i < 300; ++i) {
    {
      const auto p = test::RandomTwoView(rng, 8);
      const auto px1 = ToPixels(p.x1), px2 = ToPixels(p.x2);
      const cv::Mat F_cv = cv::findFundamentalMat(test::ToCv(px1), test::ToCv(px2), cv::FM_8POINT);
      if (FundamentalMatrix8Point(px1, px2, &Fs) == 1 && F_cv.rows == 3) {
        ++compared8;
        // Agreement, or where OpenCV differs, ours is the closer to truth
        // (OpenCV solves the normal equations, squaring the condition).
        const Eigen::Matrix3d F_true = FundamentalFromEssential(TrueE(p), kK, kK);
        const Eigen::Matrix3d F_opencv = test::FromCv<3, 3>(F_cv);
        if (ProjectiveDistance(Fs[0], F_opencv) < 1e-6 ||
            ProjectiveDistance(Fs[0], F_true) <= ProjectiveDistance(F_opencv, F_true)) {
          ++agreed8;
        }
      }
    }
    {
      const auto p = test::RandomTwoView(rng, 7);
      const auto px1 = ToPixels(p.x1), px2 = ToPixels(p.x2);
      const cv::Mat F_cv = cv::findFundamentalMat(test::ToCv(px1), test::ToCv(px2), cv::FM_7POINT);
      const int num = FundamentalMatrix7Point(px1, px2, &Fs);
      if (num > 0 && F_cv.rows >= 3) {
        // Every OpenCV solution is one of ours.
        for (int k = 0; k < F_cv.rows / 3; ++k) {
          ++compared7;
          const double d = MinDistance(Fs, test::FromCv<3, 3>(F_cv, 3 * k));
          // OpenCV's 7-point solves the cubic from a less accurate null
          // space (up to ~5e-4 off on exact data); 1e-3 still separates
          // distinct roots.
          if (d < 1e-3) ++agreed7;
          if (d >= 1e-5) std::printf("[info] FM_7POINT solution %d at distance %.3g from ours\n", k, d);
        }
      }
    }
  }
  std::printf("[info] OpenCV FM_8POINT agreement %d / %d, FM_7POINT %d / %d\n", agreed8, compared8,
              agreed7, compared7);
  EXPECT_GT(compared8, 250);
  EXPECT_GE(agreed8, 0.99 * compared8);
  EXPECT_GT(compared7, 250);
  EXPECT_GE(agreed7, 0.99 * compared7);
}

TEST(FundamentalMatrix, DegenerateInputGivesNoSolution) {
  auto rng = test::TestRng();
  std::vector<Eigen::Matrix3d> Fs;
  const auto p = test::RandomTwoView(rng, 8);
  auto px1 = ToPixels(p.x1), px2 = ToPixels(p.x2);
  // Too few / mismatched.
  EXPECT_EQ(FundamentalMatrix8Point({px1.begin(), px1.begin() + 7}, {px2.begin(), px2.begin() + 7}, &Fs), 0);
  EXPECT_EQ(FundamentalMatrix7Point(px1, px2, &Fs), 0);
  EXPECT_TRUE(Fs.empty());
  // Repeated points.
  const std::vector<Eigen::Vector2d> same1(8, px1[0]), same2(8, px2[0]);
  EXPECT_EQ(FundamentalMatrix8Point(same1, same2, &Fs), 0);
  EXPECT_EQ(FundamentalMatrix7Point({same1.begin(), same1.begin() + 7}, {same2.begin(), same2.begin() + 7}, &Fs), 0);
  // NaN.
  auto nan1 = px1;
  nan1[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(FundamentalMatrix8Point(nan1, px2, &Fs), 0);
  EXPECT_EQ(FundamentalMatrix7Point({nan1.begin(), nan1.begin() + 7}, {px2.begin(), px2.begin() + 7}, &Fs), 0);
  // All points on a plane: F is not unique (a 3-parameter family).
  for (int trial = 0; trial < 20; ++trial) {
    const auto q = test::RandomTwoView(rng, 12);
    const Eigen::Vector3d n(0.1, -0.2, 1.0);
    std::vector<Eigen::Vector2d> a, b;
    for (const auto& x : q.x1) {
      const Eigen::Vector3d X = Eigen::Vector3d(x.homogeneous()) * (4.0 / n.dot(x.homogeneous()));
      a.push_back((kK * X).hnormalized());
      b.push_back((kK * (q.cam2_from_cam1 * X)).hnormalized());
    }
    EXPECT_EQ(FundamentalMatrix8Point(a, b, &Fs), 0);
    EXPECT_EQ(FundamentalMatrix7Point({a.begin(), a.begin() + 7}, {b.begin(), b.begin() + 7}, &Fs), 0);
  }
}

TEST(EssentialFundamental, ConversionsRoundTrip) {
  auto rng = test::TestRng();
  const Eigen::Matrix3d K2 = (Eigen::Matrix3d() << 800, 0.5, 300, 0, 820, 200, 0, 0, 1).finished();
  for (int i = 0; i < 100; ++i) {
    const auto p = test::RandomTwoView(rng, 8);
    const Eigen::Matrix3d E = TrueE(p);
    const Eigen::Matrix3d F = FundamentalFromEssential(E, kK, K2);
    EXPECT_NEAR(F.norm(), 1.0, 1e-12);
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d px1 = kK * p.x1[k].homogeneous(), px2 = K2 * p.x2[k].homogeneous();
      EXPECT_LT(std::abs(px2.dot(F * px1)) / (F * px1).head<2>().norm(), 1e-9);
    }
    EXPECT_LT(ProjectiveDistance(EssentialFromFundamental(F, kK, K2), E), 1e-12);
  }
}

TEST(EssentialMatrix5Point, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 10000;
  int found = 0, total_solutions = 0;
  std::vector<Eigen::Matrix3d> Es;
  for (int i = 0; i < kInstances; ++i) {
    const auto p = test::RandomTwoView(rng, 5);
    const int num = EssentialMatrix5Point(p.rays1, p.rays2, &Es);
    EXPECT_LE(num, 10);
    total_solutions += num;
    for (const auto& E : Es) {
      ASSERT_TRUE(E.allFinite());
      ExpectEssential(E, p, 5, 1e-8);
    }
    if (MinDistance(Es, TrueE(p)) < kExactTolerance) ++found;
  }
  test::PrintRate("EssentialMatrix5Point exact", found, kInstances);
  std::printf("[info] EssentialMatrix5Point mean solutions %.3f\n", double(total_solutions) / kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
}

TEST(EssentialMatrix8Point, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 3000;
  int found = 0;
  std::vector<Eigen::Matrix3d> Es;
  for (int i = 0; i < kInstances; ++i) {
    const int n = (i % 2 == 0) ? 8 : 30;
    const auto p = test::RandomTwoView(rng, n);
    ASSERT_EQ(EssentialMatrix8Point(p.rays1, p.rays2, &Es), 1);
    ExpectEssential(Es[0], p, n, 1e-8);
    EXPECT_NEAR(Es[0].norm(), std::sqrt(2.0), 1e-12);
    if (ProjectiveDistance(Es[0], TrueE(p)) < kExactTolerance) ++found;
  }
  test::PrintRate("EssentialMatrix8Point exact (8 and 30 points)", found, kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
}

// Relative pose error of the best solution: rotation and translation
// direction, in degrees.
struct TwoViewErrors {
  std::vector<double> rotation_deg, translation_deg;
};

void AddBestError(const std::vector<Eigen::Matrix3d>& Es, const test::TwoViewProblem& p,
                  TwoViewErrors* errors) {
  double best_r = 180, best_t = 180, best = 1e300;
  for (const auto& E : Es) {
    Rigid3d pose;
    if (RelativePoseFromEssential(E, p.rays1, p.rays2, &pose, nullptr) == 0) continue;
    const double r = RotationErrorDeg(pose.rotation, p.cam2_from_cam1.rotation);
    const double t = AngleBetweenDeg(pose.translation, p.cam2_from_cam1.translation);
    if (r + t < best) {
      best = r + t;
      best_r = r;
      best_t = t;
    }
  }
  errors->rotation_deg.push_back(best_r);
  errors->translation_deg.push_back(best_t);
}

TEST(EssentialMatrix, NoiseErrorGrowsSmoothly) {
  auto rng = test::TestRng();
  std::vector<Eigen::Matrix3d> Es;
  const double noise_levels[2] = {0.5, 1.0};
  double med5[2], med8[2];
  for (int level = 0; level < 2; ++level) {
    TwoViewErrors e5, e8;
    for (int i = 0; i < 2000; ++i) {
      const auto p5 = test::RandomTwoView(rng, 5, noise_levels[level]);
      EssentialMatrix5Point(p5.rays1, p5.rays2, &Es);
      AddBestError(Es, p5, &e5);
      const auto p8 = test::RandomTwoView(rng, 50, noise_levels[level]);
      EssentialMatrix8Point(p8.rays1, p8.rays2, &Es);
      AddBestError(Es, p8, &e8);
    }
    med5[level] = test::Median(e5.rotation_deg);
    med8[level] = test::Median(e8.rotation_deg);
    std::printf("[noise] %.1f px: 5-point median rotation %.4f deg translation %.3f deg; "
                "8-point (50 pts) rotation %.4f deg translation %.3f deg\n",
                noise_levels[level], med5[level], test::Median(e5.translation_deg), med8[level],
                test::Median(e8.translation_deg));
  }
  // Roughly linear in the noise: doubling it about doubles the error.
  EXPECT_GT(med5[1] / med5[0], 1.4);
  EXPECT_LT(med5[1] / med5[0], 3.0);
  EXPECT_GT(med8[1] / med8[0], 1.4);
  EXPECT_LT(med8[1] / med8[0], 3.0);
  EXPECT_LT(med5[1], 1.0);
  EXPECT_LT(med8[1], 0.2);
}

TEST(EssentialMatrix5Point, AgreesWithOpenCV) {
  auto rng = test::TestRng();
  std::vector<Eigen::Matrix3d> Es;
  int compared = 0, agreed = 0;
  for (int i = 0; i < 300; ++i) {
    const auto p = test::RandomTwoView(rng, 5);
    if (EssentialMatrix5Point(p.rays1, p.rays2, &Es) == 0) continue;
    // With exactly 5 points OpenCV returns all its solutions stacked.
    const cv::Mat E_cv = cv::findEssentialMat(test::ToCv(p.x1), test::ToCv(p.x2), cv::Mat::eye(3, 3, CV_64F),
                                              cv::RANSAC, 0.999, 1e-3);
    for (int k = 0; k < E_cv.rows / 3; ++k) {
      ++compared;
      const double d = MinDistance(Es, test::FromCv<3, 3>(E_cv, 3 * k));
      if (d < 1e-4) ++agreed;
      if (d >= 1e-6) std::printf("[info] findEssentialMat solution %d at distance %.3g from ours\n", k, d);
    }
  }
  std::printf("[info] OpenCV findEssentialMat (5 points) agreement %d / %d\n", agreed, compared);
  EXPECT_GT(compared, 250);
  EXPECT_GE(agreed, 0.99 * compared);
}

TEST(EssentialMatrix, DegenerateInputIsSafe) {
  auto rng = test::TestRng();
  std::vector<Eigen::Matrix3d> Es;
  const auto p = test::RandomTwoView(rng, 8);
  EXPECT_EQ(EssentialMatrix5Point({p.rays1.begin(), p.rays1.begin() + 4}, {p.rays2.begin(), p.rays2.begin() + 4}, &Es), 0);
  EXPECT_EQ(EssentialMatrix8Point({p.rays1.begin(), p.rays1.begin() + 7}, {p.rays2.begin(), p.rays2.begin() + 7}, &Es), 0);
  const std::vector<Eigen::Vector3d> same1(8, p.rays1[0]), same2(8, p.rays2[0]);
  EXPECT_EQ(EssentialMatrix5Point({same1.begin(), same1.begin() + 5}, {same2.begin(), same2.begin() + 5}, &Es), 0);
  EXPECT_EQ(EssentialMatrix8Point(same1, same2, &Es), 0);
  auto nan = p.rays1;
  nan[2].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(EssentialMatrix5Point({nan.begin(), nan.begin() + 5}, {p.rays2.begin(), p.rays2.begin() + 5}, &Es), 0);
  EXPECT_EQ(EssentialMatrix8Point(nan, p.rays2, &Es), 0);
  // Pure rotation (equivalently points at infinity): t is undetermined. The
  // solvers may return solutions, but they must be finite essential matrices
  // consistent with the data.
  for (int trial = 0; trial < 200; ++trial) {
    auto q = test::RandomTwoView(rng, 8);
    for (size_t k = 0; k < q.rays1.size(); ++k) q.rays2[k] = (q.cam2_from_cam1.rotation * q.rays1[k]).normalized();
    EssentialMatrix5Point({q.rays1.begin(), q.rays1.begin() + 5}, {q.rays2.begin(), q.rays2.begin() + 5}, &Es);
    for (const auto& E : Es) ASSERT_TRUE(E.allFinite());
    EssentialMatrix8Point(q.rays1, q.rays2, &Es);
    for (const auto& E : Es) ASSERT_TRUE(E.allFinite());
  }
}

TEST(DecomposeEssentialMatrix, ContainsTruthAndMatchesOpenCV) {
  auto rng = test::TestRng();
  std::array<Rigid3d, 4> poses;
  for (int i = 0; i < 1000; ++i) {
    const auto p = test::RandomTwoView(rng, 20);
    const Eigen::Matrix3d E = TrueE(p);
    ASSERT_EQ(DecomposeEssentialMatrix(E, &poses), 4);
    const Rigid3d truth(p.cam2_from_cam1.rotation, p.cam2_from_cam1.translation.normalized());
    int matches = 0;
    for (const auto& pose : poses) {
      EXPECT_NEAR(pose.rotation.norm(), 1.0, 1e-12);
      EXPECT_NEAR(pose.translation.norm(), 1.0, 1e-12);
      if (test::PoseDistance(pose, truth) < 1e-9) ++matches;
    }
    EXPECT_EQ(matches, 1);
    // Cheirality picks the truth with every point in front.
    Rigid3d chosen;
    std::vector<char> in_front;
    EXPECT_EQ(RelativePoseFromEssential(E, p.rays1, p.rays2, &chosen, &in_front), 20);
    EXPECT_LT(test::PoseDistance(chosen, truth), 1e-9);
    EXPECT_EQ(std::count(in_front.begin(), in_front.end(), 1), 20);
    // OpenCV's decomposition gives the same rotations and translation axis.
    if (i < 200) {
      cv::Mat R1, R2, t;
      cv::decomposeEssentialMat(test::ToCvMat(E), R1, R2, t);
      const Eigen::Matrix3d cvR[2] = {test::FromCv<3, 3>(R1), test::FromCv<3, 3>(R2)};
      const Eigen::Vector3d cvt = test::FromCv<3, 1>(t);
      for (const auto& R : cvR) {
        bool seen = false;
        for (const auto& pose : poses) {
          if (RotationErrorDeg(Eigen::Quaterniond(R), pose.rotation) < 1e-7 &&
              std::min((pose.translation - cvt).norm(), (pose.translation + cvt).norm()) < 1e-9) {
            seen = true;
          }
        }
        EXPECT_TRUE(seen);
      }
    }
  }
  EXPECT_EQ(DecomposeEssentialMatrix(Eigen::Matrix3d::Zero(), &poses), 0);
  EXPECT_EQ(DecomposeEssentialMatrix(Eigen::Matrix3d::Identity() * std::nan(""), &poses), 0);
  EXPECT_EQ(DecomposeEssentialMatrix(Eigen::Vector3d(3, 1, 0).asDiagonal(), &poses), 0);
  Rigid3d untouched;
  EXPECT_EQ(RelativePoseFromEssential(Eigen::Matrix3d::Zero(), {}, {}, &untouched, nullptr), 0);
}

// An exactly essential E takes the closed-form path; one perturbed off the
// essential manifold (as a fitted E may be) takes the SVD path, which
// decomposes the nearest essential matrix. Both give proper rotations, and
// the same candidates where they overlap.
TEST(DecomposeEssentialMatrix, NearlyEssentialInputUsesTheNearestEssentialMatrix) {
  auto rng = test::TestRng();
  std::array<Rigid3d, 4> exact, perturbed;
  for (int i = 0; i < 500; ++i) {
    const auto p = test::RandomTwoView(rng, 8);
    const Eigen::Matrix3d E = TrueE(p);
    ASSERT_EQ(DecomposeEssentialMatrix(E, &exact), 4);
    const double level = (i % 2 == 0) ? 1e-9 : 1e-5;
    const Eigen::Matrix3d noisy = E + level * E.norm() * Eigen::Matrix3d::Random();
    ASSERT_EQ(DecomposeEssentialMatrix(noisy, &perturbed), 4);
    for (int k = 0; k < 4; ++k) {
      EXPECT_NEAR(perturbed[k].rotation.norm(), 1.0, 1e-12);
      EXPECT_NEAR(perturbed[k].translation.norm(), 1.0, 1e-12);
      double best = 1e9;
      for (int j = 0; j < 4; ++j) best = std::min(best, test::PoseDistance(perturbed[k], exact[j]));
      EXPECT_LT(best, 100 * level) << "instance " << i << " candidate " << k;
    }
  }
}

// Points on the plane n^T X = d in camera 1: H = R + t n^T / d.
struct PlanarTwoView {
  Eigen::Matrix3d H;  // normalized
  Eigen::Vector3d normal;
  double distance;
  test::TwoViewProblem views;
};

PlanarTwoView RandomPlanarTwoView(std::mt19937_64& rng, int n, double noise_px = 0) {
  PlanarTwoView out;
  out.views = test::RandomTwoView(rng, 1);
  const Eigen::Vector2d normal_xy = test::UniformVector2(rng, {-0.5, -0.5}, {0.5, 0.5});
  out.normal = Eigen::Vector3d(normal_xy.x(), normal_xy.y(), 1).normalized();
  out.distance = test::Uniform(rng, 2, 8);
  auto& v = out.views;
  v.points_in_cam1.clear();
  v.x1.clear();
  v.x2.clear();
  v.rays1.clear();
  v.rays2.clear();
  while (static_cast<int>(v.x1.size()) < n) {
    const Eigen::Vector3d ray = test::RandomPointInFrustum(rng);
    const Eigen::Vector3d X = ray * (out.distance / out.normal.dot(ray));
    const Eigen::Vector3d X2 = v.cam2_from_cam1 * X;
    if (X.z() > 10 || X2.z() < 0.5) continue;
    v.points_in_cam1.push_back(X);
    v.x1.push_back(test::Observe(rng, X, noise_px));
    v.x2.push_back(test::Observe(rng, X2, noise_px));
    v.rays1.push_back(v.x1.back().homogeneous().normalized());
    v.rays2.push_back(v.x2.back().homogeneous().normalized());
  }
  out.H = v.cam2_from_cam1.rotation.toRotationMatrix() +
          v.cam2_from_cam1.translation * out.normal.transpose() / out.distance;
  return out;
}

TEST(Homography4Point, ExactDataMatchesTruth) {
  auto rng = test::TestRng();
  constexpr int kInstances = 5000;
  int found = 0;
  std::vector<Eigen::Matrix3d> Hs;
  for (int i = 0; i < kInstances; ++i) {
    const int n = (i % 2 == 0) ? 4 : 20;
    const auto p = RandomPlanarTwoView(rng, n);
    const auto px1 = ToPixels(p.views.x1), px2 = ToPixels(p.views.x2);
    const Eigen::Matrix3d H_true = kK * p.H * kK.inverse();
    ASSERT_EQ(Homography4Point(px1, px2, &Hs), 1);
    EXPECT_NEAR(Hs[0].norm(), 1.0, 1e-12);
    for (int k = 0; k < n; ++k) EXPECT_LT(((Hs[0] * px1[k].homogeneous()).hnormalized() - px2[k]).norm(), 1e-6);
    if (ProjectiveDistance(Hs[0], H_true) < kExactTolerance) ++found;
  }
  test::PrintRate("Homography4Point exact (4 and 20 points)", found, kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
}

TEST(Homography4Point, AgreesWithOpenCVAndDegradesWithNoise) {
  auto rng = test::TestRng();
  std::vector<Eigen::Matrix3d> Hs;
  int agreed4 = 0, agreedN = 0;
  constexpr int kCompared = 300;
  for (int i = 0; i < kCompared; ++i) {
    const auto p = RandomPlanarTwoView(rng, 4);
    const auto px1 = ToPixels(p.views.x1), px2 = ToPixels(p.views.x2);
    ASSERT_EQ(Homography4Point(px1, px2, &Hs), 1);
    std::vector<cv::Point2f> f1, f2;
    for (int k = 0; k < 4; ++k) {
      f1.emplace_back(px1[k].x(), px1[k].y());
      f2.emplace_back(px2[k].x(), px2[k].y());
    }
    // getPerspectiveTransform works in float input; compare loosely.
    const cv::Mat H_cv = cv::getPerspectiveTransform(f1, f2);
    // Float input: agreement to float precision, or ours closer to truth.
    const Eigen::Matrix3d H_true = kK * p.H * kK.inverse();
    if (ProjectiveDistance(Hs[0], test::FromCv<3, 3>(H_cv)) < 1e-4 ||
        ProjectiveDistance(Hs[0], H_true) <= ProjectiveDistance(test::FromCv<3, 3>(H_cv), H_true)) {
      ++agreed4;
    }
    const auto q = RandomPlanarTwoView(rng, 30, 0.5);
    const auto q1 = ToPixels(q.views.x1), q2 = ToPixels(q.views.x2);
    ASSERT_EQ(Homography4Point(q1, q2, &Hs), 1);
    const cv::Mat Hq_cv = cv::findHomography(test::ToCv(q1), test::ToCv(q2), 0);
    if (ProjectiveDistance(Hs[0], test::FromCv<3, 3>(Hq_cv)) < 1e-3) ++agreedN;
  }
  std::printf("[info] OpenCV getPerspectiveTransform agreement %d / %d, findHomography(0, 0.5 px) %d / %d\n",
              agreed4, kCompared, agreedN, kCompared);
  EXPECT_GE(agreed4, 0.99 * kCompared);
  EXPECT_GE(agreedN, 0.99 * kCompared);
  // Noise: median transfer error of the truth's points.
  const double levels[2] = {0.5, 1.0};
  double med[2];
  for (int l = 0; l < 2; ++l) {
    std::vector<double> err;
    for (int i = 0; i < 2000; ++i) {
      const auto p = RandomPlanarTwoView(rng, 4, levels[l]);
      const auto px1 = ToPixels(p.views.x1);
      if (Homography4Point(px1, ToPixels(p.views.x2), &Hs) != 1) continue;
      // Error at the image centre against the true homography, in pixels.
      const Eigen::Matrix3d H_true = kK * p.H * kK.inverse();
      const Eigen::Vector3d c(640, 480, 1);
      err.push_back(((Hs[0] * c).hnormalized() - (H_true * c).hnormalized()).norm());
    }
    med[l] = test::Median(err);
    std::printf("[noise] %.1f px: Homography4Point median centre transfer error %.3f px\n", levels[l], med[l]);
  }
  EXPECT_GT(med[1] / med[0], 1.4);
  EXPECT_LT(med[1] / med[0], 3.0);
}

TEST(Homography4Point, DegenerateInputGivesNoSolution) {
  std::vector<Eigen::Matrix3d> Hs;
  const std::vector<Eigen::Vector2d> square = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const std::vector<Eigen::Vector2d> collinear = {{0, 0}, {1, 1}, {2, 2}, {0, 1}};
  EXPECT_EQ(Homography4Point(square, square, &Hs), 1);
  EXPECT_LT(ProjectiveDistance(Hs[0], Eigen::Matrix3d::Identity()), 1e-14);
  EXPECT_EQ(Homography4Point(square, collinear, &Hs), 0);
  EXPECT_EQ(Homography4Point(collinear, square, &Hs), 0);
  EXPECT_EQ(Homography4Point({square.begin(), square.begin() + 3}, {square.begin(), square.begin() + 3}, &Hs), 0);
  const std::vector<Eigen::Vector2d> repeated(6, Eigen::Vector2d(3, 4));
  EXPECT_EQ(Homography4Point(repeated, repeated, &Hs), 0);
  EXPECT_EQ(Homography4Point({repeated.begin(), repeated.begin() + 4}, square, &Hs), 0);
  auto nan = square;
  nan[1].x() = std::nan("");
  EXPECT_EQ(Homography4Point(nan, square, &Hs), 0);
  // Nearly collinear (relative area 1e-12 of the spread) in either image.
  const std::vector<Eigen::Vector2d> near_collinear = {{0, 0}, {1, 1}, {2, 2 + 1e-12}, {0, 1}};
  EXPECT_EQ(Homography4Point(square, near_collinear, &Hs), 0);
  EXPECT_EQ(Homography4Point(near_collinear, square, &Hs), 0);
  auto inf = square;
  inf[2].y() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Homography4Point(square, inf, &Hs), 0);
  // The minimal solver is scale- and translation-invariant: tiny, huge and
  // far-from-origin quadrilaterals are solved exactly.
  const Eigen::Matrix3d H_known = (Eigen::Matrix3d() << 1.1, 0.2, 0.3, -0.1, 0.9, 0.2, 0.05, -0.02, 1).finished();
  for (const double s : {1e-6, 1.0, 1e6}) {
    for (const double offset : {0.0, 1e3}) {
      std::vector<Eigen::Vector2d> a, b;
      for (const auto& q : square) {
        const Eigen::Vector2d u = q + Eigen::Vector2d(0.1 * q.y(), 0.0);
        const Eigen::Vector2d v = (H_known * u.homogeneous()).hnormalized();
        a.push_back(s * (u + Eigen::Vector2d::Constant(offset)));
        b.push_back(s * (v + Eigen::Vector2d::Constant(offset)));
      }
      ASSERT_EQ(Homography4Point(a, b, &Hs), 1) << s << " " << offset;
      EXPECT_TRUE(Hs[0].allFinite());
      for (int k = 0; k < 4; ++k) {
        EXPECT_LT(((Hs[0] * a[k].homogeneous()).hnormalized() - b[k]).norm(), 1e-9 * s * (1 + offset));
      }
    }
  }
  // All points on one line (N > 4): the DLT system is rank deficient.
  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i < 8; ++i) line.emplace_back(i, 2 * i + 1);
  EXPECT_EQ(Homography4Point(line, line, &Hs), 0);
}

TEST(DecomposeHomography, ContainsTruthAndMatchesOpenCV) {
  auto rng = test::TestRng();
  std::vector<Rigid3d> poses;
  std::vector<Eigen::Vector3d> normals;
  int found = 0;
  constexpr int kInstances = 2000;
  for (int i = 0; i < kInstances; ++i) {
    const auto p = RandomPlanarTwoView(rng, 4);
    // Any scale and sign of H is accepted.
    const double scale = (i % 2 ? -1 : 1) * test::Uniform(rng, 0.1, 10);
    ASSERT_EQ(DecomposeHomography(scale * p.H, &poses, &normals), 4);
    const Rigid3d truth(p.views.cam2_from_cam1.rotation, p.views.cam2_from_cam1.translation / p.distance);
    bool ok = false;
    for (size_t k = 0; k < poses.size(); ++k) {
      // Every candidate reproduces H.
      const Eigen::Matrix3d Hk = poses[k].rotation.toRotationMatrix() +
                                 poses[k].translation * normals[k].transpose();
      EXPECT_LT(ProjectiveDistance(Hk, p.H), 1e-9);
      if (test::PoseDistance(poses[k], truth) < 1e-8 && (normals[k] - p.normal).norm() < 1e-8) ok = true;
    }
    if (ok) ++found;
    if (i < 200) {
      std::vector<cv::Mat> Rs, ts, ns;
      const int num_cv = cv::decomposeHomographyMat(test::ToCvMat(p.H), cv::Mat::eye(3, 3, CV_64F), Rs, ts, ns);
      for (int k = 0; k < num_cv; ++k) {
        const Eigen::Matrix3d R = test::FromCv<3, 3>(Rs[k]);
        const Eigen::Vector3d n = test::FromCv<3, 1>(ns[k]);
        bool seen = false;
        for (size_t j = 0; j < poses.size(); ++j) {
          if (RotationErrorDeg(Eigen::Quaterniond(R), poses[j].rotation) < 1e-6 && (normals[j] - n).norm() < 1e-6) seen = true;
        }
        EXPECT_TRUE(seen) << "OpenCV solution " << k << " not among ours";
      }
    }
  }
  test::PrintRate("DecomposeHomography truth among candidates", found, kInstances);
  EXPECT_GE(found, 0.999 * kInstances);
  // Pure rotation: flagged by the zero normal.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  ASSERT_EQ(DecomposeHomography(2.5 * R, &poses, &normals), 1);
  EXPECT_LT(RotationErrorDeg(Eigen::Quaterniond(R), poses[0].rotation), 1e-9);
  EXPECT_EQ(normals[0].norm(), 0.0);
  EXPECT_EQ(DecomposeHomography(Eigen::Matrix3d::Zero(), &poses, &normals), 0);
  EXPECT_EQ(DecomposeHomography(Eigen::Vector3d(1, 1, 0).asDiagonal(), &poses, &normals), 0);
  EXPECT_EQ(DecomposeHomography(Eigen::Matrix3d::Constant(std::nan("")), &poses, &normals), 0);
}

}  // namespace
}  // namespace mvg
