// lib/solvers beside OpenCV on the same seeded instances (75 degree field
// of view, points 1..10 units in front). Each benchmark reports
//   time per solve, solutions = mean number of solutions per solve,
//   found = fraction of instances where some solution matches the truth
//           (pose/matrix distance < 1e-6, computed in an untimed pass).
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <map>
#include <random>
#include <vector>

#include "lib/geometry/rotation.h"
#include "lib/solvers/calibration.h"
#include "lib/solvers/essential.h"
#include "lib/solvers/fundamental.h"
#include "lib/solvers/homography.h"
#include "lib/solvers/pose.h"
#include "lib/solvers/resection.h"
#include "lib/solvers/triangulation.h"

namespace mvg {
namespace {

constexpr int kInstances = 1000;
constexpr double kFoundTolerance = 1e-6;

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
Eigen::Vector3d RandomPointInFrustum(std::mt19937_64& rng) {
  const double h = std::tan(DegToRad(37.5));
  const double y = Uniform(rng, -h, h), x = Uniform(rng, -h, h), depth = Uniform(rng, 1, 10);  // gcc's order (tests/lint/one_draw_per_call.py)
  return depth * Eigen::Vector3d(x, y, 1.0);
}
Eigen::Quaterniond RandomRotation(std::mt19937_64& rng, double max_angle_deg) {
  const double z = Uniform(rng, -1, 1), y = Uniform(rng, -1, 1), x = Uniform(rng, -1, 1);  // gcc's order (tests/lint/one_draw_per_call.py)
  const Eigen::Vector3d axis(x, y, z);
  return Eigen::Quaterniond(Eigen::AngleAxisd(DegToRad(Uniform(rng, 0, max_angle_deg)), axis.normalized()));
}

struct TwoView {
  Rigid3d cam2_from_cam1;
  Eigen::Matrix3d E;
  std::vector<Eigen::Vector3d> rays1, rays2;
  std::vector<Eigen::Vector2d> x1, x2;
  std::vector<cv::Point2d> cv1, cv2;
  Eigen::Matrix3d H;  // for planar instances
};

TwoView MakeTwoView(std::mt19937_64& rng, int n, bool planar = false) {
  TwoView v;
  const double tz = Uniform(rng, -1, 1), ty = Uniform(rng, -1, 1), tx = Uniform(rng, -1, 1);  // gcc's order (tests/lint/one_draw_per_call.py)
  Eigen::Vector3d t(tx, ty, tz);
  v.cam2_from_cam1 = Rigid3d(RandomRotation(rng, 30), t.normalized());
  v.E = EssentialFromRelativePose(v.cam2_from_cam1);
  const double ny = Uniform(rng, -0.5, 0.5), nx = Uniform(rng, -0.5, 0.5);  // gcc's order (tests/lint/one_draw_per_call.py)
  const Eigen::Vector3d normal = Eigen::Vector3d(nx, ny, 1).normalized();
  const double d = Uniform(rng, 2, 8);
  v.H = v.cam2_from_cam1.rotation.toRotationMatrix() + v.cam2_from_cam1.translation * normal.transpose() / d;
  while (static_cast<int>(v.rays1.size()) < n) {
    Eigen::Vector3d X = RandomPointInFrustum(rng);
    if (planar) X *= d / normal.dot(X);
    const Eigen::Vector3d X2 = v.cam2_from_cam1 * X;
    if (X2.z() < 0.5 || X.z() > 10) continue;
    v.rays1.push_back(X.normalized());
    v.rays2.push_back(X2.normalized());
    v.x1.push_back(X.hnormalized());
    v.x2.push_back(X2.hnormalized());
    v.cv1.emplace_back(v.x1.back().x(), v.x1.back().y());
    v.cv2.emplace_back(v.x2.back().x(), v.x2.back().y());
  }
  return v;
}

struct AbsPose {
  Rigid3d cam_from_world;
  std::vector<Eigen::Vector3d> rays, points;
  std::array<Eigen::Vector3d, 3> rays3, points3;
  std::vector<cv::Point2d> cv_x;
  std::vector<cv::Point3d> cv_X;
};

AbsPose MakeAbsPose(std::mt19937_64& rng, int n) {
  AbsPose p;
  const double tz = Uniform(rng, -1, 1), ty = Uniform(rng, -1, 1), tx = Uniform(rng, -1, 1);  // gcc's order (tests/lint/one_draw_per_call.py)
  p.cam_from_world = Rigid3d(RandomRotation(rng, 180), 5.0 * Eigen::Vector3d(tx, ty, tz));
  const Rigid3d world_from_cam = p.cam_from_world.Inverse();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d X = RandomPointInFrustum(rng);
    p.rays.push_back(X.normalized());
    p.points.push_back(world_from_cam * X);
    p.cv_x.emplace_back(X.x() / X.z(), X.y() / X.z());
    p.cv_X.emplace_back(p.points.back().x(), p.points.back().y(), p.points.back().z());
  }
  for (int i = 0; i < 3; ++i) {
    p.rays3[i] = p.rays[i];
    p.points3[i] = p.points[i];
  }
  return p;
}

double MatrixDistance(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  const Eigen::Matrix3d a = A / A.norm(), b = B / B.norm();
  return std::min((a - b).norm(), (a + b).norm());
}
double PoseDistance(const Rigid3d& a, const Rigid3d& b) {
  return DegToRad(RotationErrorDeg(a.rotation, b.rotation)) + (a.translation - b.translation).norm();
}

const std::vector<TwoView>& TwoViews(int n, bool planar = false) {
  static std::map<std::pair<int, bool>, std::vector<TwoView>> cache;
  auto& v = cache[{n, planar}];
  if (v.empty()) {
    std::mt19937_64 rng(1000 + n + (planar ? 7 : 0));
    for (int i = 0; i < kInstances; ++i) v.push_back(MakeTwoView(rng, n, planar));
  }
  return v;
}
const std::vector<AbsPose>& AbsPoses(int n) {
  static std::map<int, std::vector<AbsPose>> cache;
  auto& v = cache[n];
  if (v.empty()) {
    std::mt19937_64 rng(2000 + n);
    for (int i = 0; i < kInstances; ++i) v.push_back(MakeAbsPose(rng, n));
  }
  return v;
}

Rigid3d FromCvPose(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Re(r, c) = R.at<double>(r, c);
  }
  return Rigid3d(Re, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}
Eigen::Matrix3d FromCv3x3(const cv::Mat& m, int row0 = 0) {
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out(r, c) = m.at<double>(row0 + r, c);
  }
  return out;
}

// Runs the timed loop and sets the counters; `solve(i)` returns the number
// of solutions, `found(i)` (untimed) whether instance i finds the truth.
template <typename Solve, typename Found>
void Run(benchmark::State& state, Solve solve, Found found) {
  int hits = 0;
  long solutions = 0;
  for (int i = 0; i < kInstances; ++i) {
    solutions += solve(i);
    hits += found(i) ? 1 : 0;
  }
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(solve(i));
    if (++i == kInstances) i = 0;
  }
  state.counters["solutions"] = double(solutions) / kInstances;
  state.counters["found"] = double(hits) / kInstances;
}

// ---- P3P ----
void BM_P3P_Ours(benchmark::State& state) {
  const auto& data = AbsPoses(3);
  std::vector<Rigid3d> poses;
  Run(state, [&](int i) { return P3P(data[i].rays3, data[i].points3, &poses); },
      [&](int i) {
        P3P(data[i].rays3, data[i].points3, &poses);
        for (const auto& p : poses) if (PoseDistance(p, data[i].cam_from_world) < kFoundTolerance) return true;
        return false;
      });
}
void BM_P3P_OpenCV(benchmark::State& state) {
  const auto& data = AbsPoses(3);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  Run(state, [&](int i) { return cv::solveP3P(data[i].cv_X, data[i].cv_x, K, cv::Mat(), rvecs, tvecs, cv::SOLVEPNP_P3P); },
      [&](int i) {
        const int n = cv::solveP3P(data[i].cv_X, data[i].cv_x, K, cv::Mat(), rvecs, tvecs, cv::SOLVEPNP_P3P);
        for (int k = 0; k < n; ++k) if (PoseDistance(FromCvPose(rvecs[k], tvecs[k]), data[i].cam_from_world) < kFoundTolerance) return true;
        return false;
      });
}
void BM_P3P_AP3P_OpenCV(benchmark::State& state) {
  const auto& data = AbsPoses(3);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  Run(state, [&](int i) { return cv::solveP3P(data[i].cv_X, data[i].cv_x, K, cv::Mat(), rvecs, tvecs, cv::SOLVEPNP_AP3P); },
      [&](int i) {
        const int n = cv::solveP3P(data[i].cv_X, data[i].cv_x, K, cv::Mat(), rvecs, tvecs, cv::SOLVEPNP_AP3P);
        for (int k = 0; k < n; ++k) if (PoseDistance(FromCvPose(rvecs[k], tvecs[k]), data[i].cam_from_world) < kFoundTolerance) return true;
        return false;
      });
}

// ---- EPnP (10 points) ----
void BM_EPnP10_Ours(benchmark::State& state) {
  const auto& data = AbsPoses(10);
  std::vector<Rigid3d> poses;
  Run(state, [&](int i) { return EPnP(data[i].rays, data[i].points, &poses); },
      [&](int i) {
        return EPnP(data[i].rays, data[i].points, &poses) == 1 &&
               PoseDistance(poses[0], data[i].cam_from_world) < kFoundTolerance;
      });
}
void BM_EPnP10_OpenCV(benchmark::State& state) {
  const auto& data = AbsPoses(10);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat rvec, tvec;
  Run(state, [&](int i) { return int(cv::solvePnP(data[i].cv_X, data[i].cv_x, K, cv::Mat(), rvec, tvec, false, cv::SOLVEPNP_EPNP)); },
      [&](int i) {
        cv::solvePnP(data[i].cv_X, data[i].cv_x, K, cv::Mat(), rvec, tvec, false, cv::SOLVEPNP_EPNP);
        return PoseDistance(FromCvPose(rvec, tvec), data[i].cam_from_world) < kFoundTolerance;
      });
}
void BM_DltPnP10_Ours(benchmark::State& state) {
  const auto& data = AbsPoses(10);
  std::vector<Rigid3d> poses;
  Run(state, [&](int i) { return DltPnP(data[i].rays, data[i].points, &poses); },
      [&](int i) {
        return DltPnP(data[i].rays, data[i].points, &poses) == 1 &&
               PoseDistance(poses[0], data[i].cam_from_world) < kFoundTolerance;
      });
}

// ---- Essential matrices ----
void BM_E5pt_Ours(benchmark::State& state) {
  const auto& data = TwoViews(5);
  std::vector<Eigen::Matrix3d> Es;
  Run(state, [&](int i) { return EssentialMatrix5Point(data[i].rays1, data[i].rays2, &Es); },
      [&](int i) {
        EssentialMatrix5Point(data[i].rays1, data[i].rays2, &Es);
        for (const auto& E : Es) if (MatrixDistance(E, data[i].E) < kFoundTolerance) return true;
        return false;
      });
}
void BM_E5pt_OpenCV(benchmark::State& state) {
  const auto& data = TwoViews(5);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  Run(state, [&](int i) { return cv::findEssentialMat(data[i].cv1, data[i].cv2, K, cv::RANSAC, 0.999, 1e-3).rows / 3; },
      [&](int i) {
        const cv::Mat E = cv::findEssentialMat(data[i].cv1, data[i].cv2, K, cv::RANSAC, 0.999, 1e-3);
        for (int k = 0; k < E.rows / 3; ++k) if (MatrixDistance(FromCv3x3(E, 3 * k), data[i].E) < kFoundTolerance) return true;
        return false;
      });
}
void BM_E8pt_Ours(benchmark::State& state) {
  const auto& data = TwoViews(8);
  std::vector<Eigen::Matrix3d> Es;
  Run(state, [&](int i) { return EssentialMatrix8Point(data[i].rays1, data[i].rays2, &Es); },
      [&](int i) {
        return EssentialMatrix8Point(data[i].rays1, data[i].rays2, &Es) == 1 &&
               MatrixDistance(Es[0], data[i].E) < kFoundTolerance;
      });
}
void BM_RelativePoseFromE_Ours(benchmark::State& state) {
  const auto& data = TwoViews(8);
  Rigid3d pose;
  Run(state, [&](int i) { return RelativePoseFromEssential(data[i].E, data[i].rays1, data[i].rays2, &pose, nullptr) > 0; },
      [&](int i) {
        RelativePoseFromEssential(data[i].E, data[i].rays1, data[i].rays2, &pose, nullptr);
        return PoseDistance(pose, data[i].cam2_from_cam1) < kFoundTolerance;
      });
}
void BM_RelativePoseFromE_OpenCV(benchmark::State& state) {
  const auto& data = TwoViews(8);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat R, t;
  auto E_cv = [&](int i) {
    cv::Mat E(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r) for (int c = 0; c < 3; ++c) E.at<double>(r, c) = data[i].E(r, c);
    return E;
  };
  std::vector<cv::Mat> Es;
  for (int i = 0; i < kInstances; ++i) Es.push_back(E_cv(i));
  Run(state, [&](int i) { return cv::recoverPose(Es[i], data[i].cv1, data[i].cv2, K, R, t) > 0; },
      [&](int i) {
        cv::recoverPose(Es[i], data[i].cv1, data[i].cv2, K, R, t);
        const Rigid3d pose(FromCv3x3(R), Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)));
        return PoseDistance(pose, data[i].cam2_from_cam1) < kFoundTolerance;
      });
}

// ---- Fundamental matrices (pixels, f = 1000) ----
struct PixelPairs {
  std::vector<std::vector<Eigen::Vector2d>> p1, p2;
  std::vector<std::vector<cv::Point2d>> c1, c2;
  std::vector<Eigen::Matrix3d> F;
};
const PixelPairs& Pixels(int n) {
  static std::map<int, PixelPairs> cache;
  auto& out = cache[n];
  if (out.F.empty()) {
    const Eigen::Matrix3d K = (Eigen::Matrix3d() << 1000, 0, 640, 0, 1000, 480, 0, 0, 1).finished();
    for (const auto& v : TwoViews(n)) {
      std::vector<Eigen::Vector2d> a, b;
      std::vector<cv::Point2d> ca, cb;
      for (int k = 0; k < n; ++k) {
        a.push_back((K * v.x1[k].homogeneous()).hnormalized());
        b.push_back((K * v.x2[k].homogeneous()).hnormalized());
        ca.emplace_back(a.back().x(), a.back().y());
        cb.emplace_back(b.back().x(), b.back().y());
      }
      out.p1.push_back(a);
      out.p2.push_back(b);
      out.c1.push_back(ca);
      out.c2.push_back(cb);
      out.F.push_back(FundamentalFromEssential(v.E, K, K));
    }
  }
  return out;
}
void BM_F7pt_Ours(benchmark::State& state) {
  const auto& d = Pixels(7);
  std::vector<Eigen::Matrix3d> Fs;
  Run(state, [&](int i) { return FundamentalMatrix7Point(d.p1[i], d.p2[i], &Fs); },
      [&](int i) {
        FundamentalMatrix7Point(d.p1[i], d.p2[i], &Fs);
        for (const auto& F : Fs) if (MatrixDistance(F, d.F[i]) < kFoundTolerance) return true;
        return false;
      });
}
void BM_F7pt_OpenCV(benchmark::State& state) {
  const auto& d = Pixels(7);
  Run(state, [&](int i) { return cv::findFundamentalMat(d.c1[i], d.c2[i], cv::FM_7POINT).rows / 3; },
      [&](int i) {
        const cv::Mat F = cv::findFundamentalMat(d.c1[i], d.c2[i], cv::FM_7POINT);
        for (int k = 0; k < F.rows / 3; ++k) if (MatrixDistance(FromCv3x3(F, 3 * k), d.F[i]) < kFoundTolerance) return true;
        return false;
      });
}
void BM_F8pt_Ours(benchmark::State& state) {
  const auto& d = Pixels(8);
  std::vector<Eigen::Matrix3d> Fs;
  Run(state, [&](int i) { return FundamentalMatrix8Point(d.p1[i], d.p2[i], &Fs); },
      [&](int i) { return FundamentalMatrix8Point(d.p1[i], d.p2[i], &Fs) == 1 && MatrixDistance(Fs[0], d.F[i]) < kFoundTolerance; });
}
void BM_F8pt_OpenCV(benchmark::State& state) {
  const auto& d = Pixels(8);
  Run(state, [&](int i) { return cv::findFundamentalMat(d.c1[i], d.c2[i], cv::FM_8POINT).rows / 3; },
      [&](int i) {
        const cv::Mat F = cv::findFundamentalMat(d.c1[i], d.c2[i], cv::FM_8POINT);
        return F.rows == 3 && MatrixDistance(FromCv3x3(F), d.F[i]) < kFoundTolerance;
      });
}

// ---- Homography (4 points, normalized coordinates of a planar scene) ----
void BM_H4pt_Ours(benchmark::State& state) {
  const auto& data = TwoViews(4, true);
  std::vector<Eigen::Matrix3d> Hs;
  Run(state, [&](int i) { return Homography4Point(data[i].x1, data[i].x2, &Hs); },
      [&](int i) { return Homography4Point(data[i].x1, data[i].x2, &Hs) == 1 && MatrixDistance(Hs[0], data[i].H) < kFoundTolerance; });
}
void BM_H4pt_OpenCV_findHomography(benchmark::State& state) {
  const auto& data = TwoViews(4, true);
  Run(state, [&](int i) { return cv::findHomography(data[i].cv1, data[i].cv2, 0).rows / 3; },
      [&](int i) {
        const cv::Mat H = cv::findHomography(data[i].cv1, data[i].cv2, 0);
        return H.rows == 3 && MatrixDistance(FromCv3x3(H), data[i].H) < kFoundTolerance;
      });
}
void BM_H4pt_OpenCV_getPerspectiveTransform(benchmark::State& state) {
  const auto& data = TwoViews(4, true);
  std::vector<std::array<cv::Point2f, 4>> f1(kInstances), f2(kInstances);
  for (int i = 0; i < kInstances; ++i) {
    for (int k = 0; k < 4; ++k) {
      f1[i][k] = cv::Point2f(data[i].cv1[k].x, data[i].cv1[k].y);
      f2[i][k] = cv::Point2f(data[i].cv2[k].x, data[i].cv2[k].y);
    }
  }
  Run(state, [&](int i) { return cv::getPerspectiveTransform(f1[i].data(), f2[i].data()).rows / 3; },
      [&](int i) {
        return MatrixDistance(FromCv3x3(cv::getPerspectiveTransform(f1[i].data(), f2[i].data())), data[i].H) < kFoundTolerance;
      });
}

// ---- Two-view triangulation ----
struct TriData {
  std::vector<std::vector<Eigen::Matrix3x4d>> cams;
  std::vector<std::vector<Eigen::Vector2d>> points;
  std::vector<Eigen::Vector3d> truth;
  std::vector<cv::Mat> P1, P2, x1, x2;
};
const TriData& Triangulations() {
  static TriData d;
  if (d.truth.empty()) {
    for (const auto& v : TwoViews(1)) {
      d.cams.push_back({Rigid3d().ToMatrix(), v.cam2_from_cam1.ToMatrix()});
      d.points.push_back({v.x1[0], v.x2[0]});
      d.truth.push_back(v.rays1[0] / v.rays1[0].z() * 1.0);
      cv::Mat P1(3, 4, CV_64F), P2(3, 4, CV_64F);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) {
          P1.at<double>(r, c) = d.cams.back()[0](r, c);
          P2.at<double>(r, c) = d.cams.back()[1](r, c);
        }
      }
      d.P1.push_back(P1);
      d.P2.push_back(P2);
      d.x1.push_back((cv::Mat_<double>(2, 1) << v.x1[0].x(), v.x1[0].y()));
      d.x2.push_back((cv::Mat_<double>(2, 1) << v.x2[0].x(), v.x2[0].y()));
    }
  }
  return d;
}
bool SameRay(const Eigen::Vector3d& X, const Eigen::Vector2d& x1) {
  // The truth's depth is not stored; the point must project to x1 exactly.
  return (X.hnormalized() - x1).norm() < kFoundTolerance;
}
void BM_TriangulateDlt2_Ours(benchmark::State& state) {
  const auto& d = Triangulations();
  Eigen::Vector3d X;
  Run(state, [&](int i) { return int(TriangulateDlt(d.cams[i], d.points[i], &X)); },
      [&](int i) { return TriangulateDlt(d.cams[i], d.points[i], &X) && SameRay(X, d.points[i][0]) &&
                          ((d.cams[i][1] * X.homogeneous()).hnormalized() - d.points[i][1]).norm() < kFoundTolerance; });
}
void BM_TriangulateDlt2_OpenCV(benchmark::State& state) {
  const auto& d = Triangulations();
  cv::Mat X;
  Run(state, [&](int i) { cv::triangulatePoints(d.P1[i], d.P2[i], d.x1[i], d.x2[i], X); return 1; },
      [&](int i) {
        cv::triangulatePoints(d.P1[i], d.P2[i], d.x1[i], d.x2[i], X);
        const Eigen::Vector3d Xe(X.at<double>(0) / X.at<double>(3), X.at<double>(1) / X.at<double>(3), X.at<double>(2) / X.at<double>(3));
        return SameRay(Xe, d.points[i][0]) && ((d.cams[i][1] * Xe.homogeneous()).hnormalized() - d.points[i][1]).norm() < kFoundTolerance;
      });
}
void BM_TriangulateMidpoint2_Ours(benchmark::State& state) {
  const auto& d = Triangulations();
  Eigen::Vector3d X;
  Run(state, [&](int i) { return int(TriangulateMidpoint(d.cams[i], d.points[i], &X)); },
      [&](int i) { return TriangulateMidpoint(d.cams[i], d.points[i], &X) && SameRay(X, d.points[i][0]); });
}
void BM_TriangulateOptimal_Ours(benchmark::State& state) {
  const auto& d = Triangulations();
  Eigen::Vector3d X;
  Run(state, [&](int i) { return int(TriangulateOptimal(d.cams[i][0], d.cams[i][1], d.points[i][0], d.points[i][1], &X)); },
      [&](int i) { return TriangulateOptimal(d.cams[i][0], d.cams[i][1], d.points[i][0], d.points[i][1], &X) && SameRay(X, d.points[i][0]); });
}

// ---- Essential decomposition ----
void BM_DecomposeE_Ours(benchmark::State& state) {
  const auto& data = TwoViews(5);
  std::array<Rigid3d, 4> poses;
  Run(state, [&](int i) { return DecomposeEssentialMatrix(data[i].E, &poses); },
      [&](int i) {
        DecomposeEssentialMatrix(data[i].E, &poses);
        for (const auto& p : poses) if (PoseDistance(p, data[i].cam2_from_cam1) < kFoundTolerance) return true;
        return false;
      });
}
void BM_DecomposeE_OpenCV(benchmark::State& state) {
  const auto& data = TwoViews(5);
  std::vector<cv::Mat> Es;
  for (const auto& v : data) {
    cv::Mat E(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r) for (int c = 0; c < 3; ++c) E.at<double>(r, c) = v.E(r, c);
    Es.push_back(E);
  }
  cv::Mat R1, R2, t;
  Run(state, [&](int i) { cv::decomposeEssentialMat(Es[i], R1, R2, t); return 4; },
      [&](int i) {
        cv::decomposeEssentialMat(Es[i], R1, R2, t);
        const Eigen::Vector3d te(t.at<double>(0), t.at<double>(1), t.at<double>(2));
        for (const cv::Mat& R : {R1, R2}) {
          for (double sign : {1.0, -1.0}) {
            if (PoseDistance(Rigid3d(FromCv3x3(R), sign * te), data[i].cam2_from_cam1) < kFoundTolerance) return true;
          }
        }
        return false;
      });
}

// ---- Homography decomposition ----
void BM_DecomposeH_Ours(benchmark::State& state) {
  const auto& data = TwoViews(4, true);
  std::vector<Rigid3d> poses;
  std::vector<Eigen::Vector3d> normals;
  Run(state, [&](int i) { return DecomposeHomography(data[i].H, &poses, &normals); },
      [&](int i) {
        DecomposeHomography(data[i].H, &poses, &normals);
        for (const auto& p : poses) {
          if (RotationErrorDeg(p.rotation, data[i].cam2_from_cam1.rotation) < RadToDeg(kFoundTolerance)) return true;
        }
        return false;
      });
}
void BM_DecomposeH_OpenCV(benchmark::State& state) {
  const auto& data = TwoViews(4, true);
  std::vector<cv::Mat> Hs;
  for (const auto& v : data) {
    cv::Mat H(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r) for (int c = 0; c < 3; ++c) H.at<double>(r, c) = v.H(r, c);
    Hs.push_back(H);
  }
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  std::vector<cv::Mat> Rs, ts, ns;
  Run(state, [&](int i) { return cv::decomposeHomographyMat(Hs[i], K, Rs, ts, ns); },
      [&](int i) {
        const int n = cv::decomposeHomographyMat(Hs[i], K, Rs, ts, ns);
        for (int k = 0; k < n; ++k) {
          if (RotationErrorDeg(Eigen::Quaterniond(FromCv3x3(Rs[k])), data[i].cam2_from_cam1.rotation) < RadToDeg(kFoundTolerance)) return true;
        }
        return false;
      });
}

// ---- Calibration: DLT resection, RQ, Zhang (pixels, f = 1000) ----
const Eigen::Matrix3d kPixelK = (Eigen::Matrix3d() << 1000, 0, 640, 0, 1000, 480, 0, 0, 1).finished();
bool SameCamera(const Eigen::Matrix3d& K, const Rigid3d& pose, const Eigen::Matrix3d& K_true, const Rigid3d& pose_true) {
  return (K - K_true).norm() / K_true.norm() < kFoundTolerance && PoseDistance(pose, pose_true) < kFoundTolerance;
}
struct Resections {
  std::vector<std::vector<Eigen::Vector2d>> px;
  std::vector<Eigen::Matrix3x4d> P;
  std::vector<cv::Mat> cvP;
};
const Resections& ResectionData() {
  static Resections d;
  if (d.px.empty()) {
    for (const auto& a : AbsPoses(10)) {
      std::vector<Eigen::Vector2d> px;
      for (const auto& X : a.points) px.push_back((kPixelK * (a.cam_from_world * X)).hnormalized());
      d.px.push_back(px);
      d.P.push_back(kPixelK * a.cam_from_world.ToMatrix());
      cv::Mat P(3, 4, CV_64F);
      for (int r = 0; r < 3; ++r) for (int c = 0; c < 4; ++c) P.at<double>(r, c) = d.P.back()(r, c);
      d.cvP.push_back(P);
    }
  }
  return d;
}
void BM_DltResection10_Ours(benchmark::State& state) {
  const auto& data = AbsPoses(10);
  const auto& d = ResectionData();
  Eigen::Matrix3x4d P;
  Run(state, [&](int i) { return int(ResectionDlt(d.px[i], data[i].points, &P)); },
      [&](int i) {
        Eigen::Matrix3d K;
        Rigid3d pose;
        return ResectionDlt(d.px[i], data[i].points, &P) && DecomposeProjectionMatrix(P, &K, &pose) &&
               SameCamera(K, pose, kPixelK, data[i].cam_from_world);
      });
}
void BM_DecomposeP_Ours(benchmark::State& state) {
  const auto& data = AbsPoses(10);
  const auto& d = ResectionData();
  Eigen::Matrix3d K;
  Rigid3d pose;
  Run(state, [&](int i) { return int(DecomposeProjectionMatrix(d.P[i], &K, &pose)); },
      [&](int i) { return DecomposeProjectionMatrix(d.P[i], &K, &pose) && SameCamera(K, pose, kPixelK, data[i].cam_from_world); });
}
void BM_DecomposeP_OpenCV(benchmark::State& state) {
  const auto& data = AbsPoses(10);
  const auto& d = ResectionData();
  cv::Mat K, R, C;
  Run(state, [&](int i) { cv::decomposeProjectionMatrix(d.cvP[i], K, R, C); return 1; },
      [&](int i) {
        cv::decomposeProjectionMatrix(d.cvP[i], K, R, C);
        const Eigen::Matrix3d Ke = FromCv3x3(K) / K.at<double>(2, 2), Re = FromCv3x3(R);
        const Eigen::Vector3d center(C.at<double>(0) / C.at<double>(3), C.at<double>(1) / C.at<double>(3), C.at<double>(2) / C.at<double>(3));
        return SameCamera(Ke, Rigid3d(Re, -Re * center), kPixelK, data[i].cam_from_world);
      });
}

// Zhang: 5 views of an 8 x 6 planar grid (square 3 cm), each view tilted up
// to 40 degrees and 0.4..1 m away, zero skew.
struct ZhangInstance {
  std::vector<std::vector<Eigen::Vector2d>> px, target;
  std::vector<Rigid3d> cams_from_target;
  std::vector<std::vector<cv::Point3f>> cv_object;
  std::vector<std::vector<cv::Point2f>> cv_image;
};
const std::vector<ZhangInstance>& ZhangData() {
  static std::vector<ZhangInstance> v;
  if (v.empty()) {
    std::mt19937_64 rng(3000);
    std::vector<Eigen::Vector2d> grid;
    for (int r = 0; r < 6; ++r) for (int c = 0; c < 8; ++c) grid.emplace_back(0.03 * (c - 3.5), 0.03 * (r - 2.5));
    while (static_cast<int>(v.size()) < kInstances) {
      ZhangInstance z;
      for (int view = 0; view < 5; ++view) {
        const Eigen::Quaterniond R = RandomRotation(rng, 40);
        const double tz = Uniform(rng, 0.4, 1.0), ty = Uniform(rng, -0.1, 0.1), tx = Uniform(rng, -0.1, 0.1);  // gcc's order (tests/lint/one_draw_per_call.py)
        const Eigen::Vector3d t(tx, ty, tz);
        z.cams_from_target.emplace_back(R, t);
        std::vector<Eigen::Vector2d> px;
        std::vector<cv::Point3f> obj;
        std::vector<cv::Point2f> img;
        for (const auto& g : grid) {
          px.push_back((kPixelK * (z.cams_from_target.back() * Eigen::Vector3d(g.x(), g.y(), 0))).hnormalized());
          obj.emplace_back(g.x(), g.y(), 0.f);
          img.emplace_back(px.back().x(), px.back().y());
        }
        z.px.push_back(px);
        z.target.push_back(grid);
        z.cv_object.push_back(obj);
        z.cv_image.push_back(img);
      }
      v.push_back(z);
    }
  }
  return v;
}
void BM_Zhang5Views_Ours(benchmark::State& state) {
  const auto& data = ZhangData();
  Eigen::Matrix3d K;
  std::vector<Rigid3d> poses;
  Run(state, [&](int i) { return int(CalibrateZhang(data[i].px, data[i].target, &K, &poses)); },
      [&](int i) {
        if (!CalibrateZhang(data[i].px, data[i].target, &K, &poses)) return false;
        for (int v = 0; v < 5; ++v) if (!SameCamera(K, poses[v], kPixelK, data[i].cams_from_target[v])) return false;
        return true;
      });
}
// OpenCV has no closed-form-only entry point with a free principal point:
// calibrateCamera (its closed-form start, then Levenberg-Marquardt) with
// the distortion fixed at zero, on float points.
void BM_Zhang5Views_OpenCV_calibrateCamera(benchmark::State& state) {
  const auto& data = ZhangData();
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  const int flags = cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3;
  Run(state, [&](int i) { cv::calibrateCamera(data[i].cv_object, data[i].cv_image, cv::Size(1280, 960), K, dist, rvecs, tvecs, flags); return 1; },
      [&](int i) {
        cv::calibrateCamera(data[i].cv_object, data[i].cv_image, cv::Size(1280, 960), K, dist, rvecs, tvecs, flags);
        for (int v = 0; v < 5; ++v) if (!SameCamera(FromCv3x3(K), FromCvPose(rvecs[v], tvecs[v]), kPixelK, data[i].cams_from_target[v])) return false;
        return true;
      });
}

BENCHMARK(BM_P3P_Ours);
BENCHMARK(BM_P3P_OpenCV);
BENCHMARK(BM_P3P_AP3P_OpenCV);
BENCHMARK(BM_EPnP10_Ours);
BENCHMARK(BM_EPnP10_OpenCV);
BENCHMARK(BM_DltPnP10_Ours);
BENCHMARK(BM_E5pt_Ours);
BENCHMARK(BM_E5pt_OpenCV);
BENCHMARK(BM_E8pt_Ours);
BENCHMARK(BM_RelativePoseFromE_Ours);
BENCHMARK(BM_RelativePoseFromE_OpenCV);
BENCHMARK(BM_F7pt_Ours);
BENCHMARK(BM_F7pt_OpenCV);
BENCHMARK(BM_F8pt_Ours);
BENCHMARK(BM_F8pt_OpenCV);
BENCHMARK(BM_H4pt_Ours);
BENCHMARK(BM_H4pt_OpenCV_findHomography);
BENCHMARK(BM_H4pt_OpenCV_getPerspectiveTransform);
BENCHMARK(BM_TriangulateDlt2_Ours);
BENCHMARK(BM_TriangulateDlt2_OpenCV);
BENCHMARK(BM_TriangulateMidpoint2_Ours);
BENCHMARK(BM_TriangulateOptimal_Ours);
BENCHMARK(BM_DecomposeE_Ours);
BENCHMARK(BM_DecomposeE_OpenCV);
BENCHMARK(BM_DecomposeH_Ours);
BENCHMARK(BM_DecomposeH_OpenCV);
BENCHMARK(BM_DltResection10_Ours);
BENCHMARK(BM_DecomposeP_Ours);
BENCHMARK(BM_DecomposeP_OpenCV);
BENCHMARK(BM_Zhang5Views_Ours);
BENCHMARK(BM_Zhang5Views_OpenCV_calibrateCamera);

}  // namespace
}  // namespace mvg

BENCHMARK_MAIN();
