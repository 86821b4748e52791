// RANSAC on 1000 correspondences with 50% outliers at 1 px noise: mvg
// against OpenCV on the same inputs, for the essential matrix (mvg 5-point
// LO-RANSAC + refinement vs findEssentialMat + recoverPose with RANSAC and
// USAC_MAGSAC) and PnP (mvg P3P LO-RANSAC + refinement vs solvePnPRansac
// P3P / EPNP / SQPNP). Each benchmark reports the median rotation error over
// its problems as a counter. Run: build/bench/robust_bench
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "lib/geometry/rotation.h"
#include "lib/estimators/absolute_pose.h"
#include "lib/estimators/two_view_geometry.h"
#include "tests/robust/synthetic.h"

namespace mvg {
namespace {

constexpr int kNumProblems = 16;
constexpr int kNumCorrespondences = 1000;
constexpr double kOutlierRatio = 0.5;
constexpr double kNoisePx = 1.0;
constexpr double kThresholdPx = 2.0;

const std::vector<synthetic::TwoViewProblem>& TwoViewProblems() {
  static const auto* problems = [] {
    auto* p = new std::vector<synthetic::TwoViewProblem>;
    std::mt19937_64 rng(42);
    for (int i = 0; i < kNumProblems; ++i) {
      p->push_back(synthetic::MakeTwoViewProblem(rng, kNumCorrespondences, kOutlierRatio, kNoisePx));
    }
    return p;
  }();
  return *problems;
}

const std::vector<synthetic::PnPProblem>& PnPProblems() {
  static const auto* problems = [] {
    auto* p = new std::vector<synthetic::PnPProblem>;
    std::mt19937_64 rng(43);
    for (int i = 0; i < kNumProblems; ++i) {
      p->push_back(synthetic::MakePnPProblem(rng, kNumCorrespondences, kOutlierRatio, kNoisePx));
    }
    return p;
  }();
  return *problems;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void BM_Essential_Mvg(benchmark::State& state) {
  const auto& problems = TwoViewProblems();
  std::vector<double> errors(problems.size());
  size_t i = 0;
  for (auto _ : state) {
    const auto& problem = problems[i % problems.size()];
    TwoViewGeometryOptions options;
    options.method = TwoViewMethod::kFivePoint;
    options.max_error_px = kThresholdPx;
    options.ransac.confidence = 0.999;
    options.ransac.random_seed = i;
    const TwoViewGeometry g = EstimateTwoViewGeometry(options, &problem.camera1, problem.keypoints1, &problem.camera2,
                                                      problem.keypoints2, problem.matches);
    errors[i % problems.size()] = RotationErrorDeg(g.cam2_from_cam1.rotation, problem.cam2_from_cam1.rotation);
    ++i;
  }
  state.counters["median_rot_err_deg"] = Median(errors);
}

void EssentialOpenCV(benchmark::State& state, int method) {
  const auto& problems = TwoViewProblems();
  std::vector<std::vector<cv::Point2d>> n1(problems.size()), n2(problems.size());
  for (size_t p = 0; p < problems.size(); ++p) {
    for (size_t k = 0; k < problems[p].matches.size(); ++k) {
      const Eigen::Vector2d a = problems[p].camera1.CamFromImg(problems[p].keypoints1[k]).hnormalized();
      const Eigen::Vector2d b = problems[p].camera2.CamFromImg(problems[p].keypoints2[k]).hnormalized();
      n1[p].emplace_back(a.x(), a.y());
      n2[p].emplace_back(b.x(), b.y());
    }
  }
  std::vector<double> errors(problems.size());
  size_t i = 0;
  for (auto _ : state) {
    const size_t p = i % problems.size();
    cv::setRNGSeed(static_cast<int>(i));
    cv::Mat mask, R, t;
    const cv::Mat E = cv::findEssentialMat(n1[p], n2[p], cv::Mat::eye(3, 3, CV_64F), method, 0.999,
                                           kThresholdPx / 510.0, 10000, mask);
    double error = 180;
    if (E.rows == 3 && E.cols == 3 && cv::recoverPose(E, n1[p], n2[p], cv::Mat::eye(3, 3, CV_64F), R, t, mask) > 0) {
      Eigen::Matrix3d Re;
      cv::cv2eigen(R, Re);
      error = RotationErrorDeg(Re, problems[p].cam2_from_cam1.rotation.toRotationMatrix());
    }
    errors[p] = error;
    ++i;
  }
  state.counters["median_rot_err_deg"] = Median(errors);
}
void BM_Essential_OpenCV_RANSAC(benchmark::State& state) { EssentialOpenCV(state, cv::RANSAC); }
void BM_Essential_OpenCV_MAGSAC(benchmark::State& state) { EssentialOpenCV(state, cv::USAC_MAGSAC); }

void BM_PnP_Mvg(benchmark::State& state) {
  const auto& problems = PnPProblems();
  std::vector<double> errors(problems.size());
  size_t i = 0;
  for (auto _ : state) {
    const auto& problem = problems[i % problems.size()];
    AbsolutePoseOptions options;
    options.max_error_px = 2 * kThresholdPx;
    options.ransac.confidence = 0.999;
    options.ransac.random_seed = i;
    const auto r = EstimateAbsolutePose(options, problem.camera, problem.points2D, problem.points3D);
    errors[i % problems.size()] = r.success ? RotationErrorDeg(r.cam_from_world.rotation, problem.cam_from_world.rotation) : 180;
    ++i;
  }
  state.counters["median_rot_err_deg"] = Median(errors);
}

void PnPOpenCV(benchmark::State& state, int flag) {
  const auto& problems = PnPProblems();
  std::vector<std::vector<cv::Point3d>> object(problems.size());
  std::vector<std::vector<cv::Point2d>> image(problems.size());
  for (size_t p = 0; p < problems.size(); ++p) {
    for (size_t k = 0; k < problems[p].points2D.size(); ++k) {
      object[p].emplace_back(problems[p].points3D[k].x(), problems[p].points3D[k].y(), problems[p].points3D[k].z());
      image[p].emplace_back(problems[p].points2D[k].x() - 0.5, problems[p].points2D[k].y() - 0.5);
    }
  }
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 500, 0, 319.5, 0, 500, 239.5, 0, 0, 1);
  std::vector<double> errors(problems.size());
  size_t i = 0;
  for (auto _ : state) {
    const size_t p = i % problems.size();
    cv::setRNGSeed(static_cast<int>(i));
    cv::Mat rvec, tvec;
    const bool ok = cv::solvePnPRansac(object[p], image[p], K, cv::Mat(), rvec, tvec, false, 10000,
                                       static_cast<float>(2 * kThresholdPx), 0.999, cv::noArray(), flag);
    double error = 180;
    if (ok) {
      Eigen::Vector3d aa;
      cv::cv2eigen(rvec, aa);
      error = RotationErrorDeg(RotationFromAngleAxis(aa), problems[p].cam_from_world.rotation.toRotationMatrix());
    }
    errors[p] = error;
    ++i;
  }
  state.counters["median_rot_err_deg"] = Median(errors);
}
void BM_PnP_OpenCV_P3P(benchmark::State& state) { PnPOpenCV(state, cv::SOLVEPNP_P3P); }
void BM_PnP_OpenCV_EPNP(benchmark::State& state) { PnPOpenCV(state, cv::SOLVEPNP_EPNP); }
void BM_PnP_OpenCV_SQPNP(benchmark::State& state) { PnPOpenCV(state, cv::SOLVEPNP_SQPNP); }

BENCHMARK(BM_Essential_Mvg)->Unit(benchmark::kMillisecond)->Iterations(4 * kNumProblems);
BENCHMARK(BM_Essential_OpenCV_RANSAC)->Unit(benchmark::kMillisecond)->Iterations(4 * kNumProblems);
BENCHMARK(BM_Essential_OpenCV_MAGSAC)->Unit(benchmark::kMillisecond)->Iterations(4 * kNumProblems);
BENCHMARK(BM_PnP_Mvg)->Unit(benchmark::kMillisecond)->Iterations(4 * kNumProblems);
BENCHMARK(BM_PnP_OpenCV_P3P)->Unit(benchmark::kMillisecond)->Iterations(4 * kNumProblems);
BENCHMARK(BM_PnP_OpenCV_EPNP)->Unit(benchmark::kMillisecond)->Iterations(4 * kNumProblems);
BENCHMARK(BM_PnP_OpenCV_SQPNP)->Unit(benchmark::kMillisecond)->Iterations(4 * kNumProblems);

}  // namespace
}  // namespace mvg

BENCHMARK_MAIN();
