// Synthetic ground truth for the solver tests: cameras with a 75 degree
// field of view, points 1 to 10 units in front, pixel noise at f = 1000.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "lib/geometry/rigid3d.h"
#include "lib/geometry/rotation.h"
#include "tests/test_util.h"

namespace mvg::test {

constexpr double kFocalPx = 1000.0;
constexpr double kHalfFovDeg = 37.5;
// Exact-data tolerance of the brief: some solution matches truth to 1e-8.
constexpr double kExactTolerance = 1e-8;

// A point in the camera frame inside the 75 degree field of view (square
// frustum), at depth 1..10.
inline Eigen::Vector3d RandomPointInFrustum(std::mt19937_64& rng) {
  const double h = std::tan(DegToRad(kHalfFovDeg));
  const double depth = Uniform(rng, 1, 10);
  const Eigen::Vector2d xy = UniformVector2(rng, {-h, -h}, {h, h});
  return depth * Eigen::Vector3d(xy.x(), xy.y(), 1.0);
}

// Normalized coordinates with Gaussian pixel noise (sigma noise_px at f = 1000).
inline Eigen::Vector2d Observe(std::mt19937_64& rng, const Eigen::Vector3d& point_in_cam, double noise_px) {
  Eigen::Vector2d x = point_in_cam.hnormalized();
  if (noise_px > 0) {
    std::normal_distribution<double> normal(0.0, noise_px / kFocalPx);
    x += test::DrawVector2(normal, rng);
  }
  return x;
}

struct TwoViewProblem {
  Rigid3d cam2_from_cam1;
  std::vector<Eigen::Vector3d> points_in_cam1;
  std::vector<Eigen::Vector2d> x1, x2;        // normalized coordinates
  std::vector<Eigen::Vector3d> rays1, rays2;  // unit bearing vectors
};

// Camera 2 is rotated up to max_rotation_deg and translated by a baseline
// of length baseline in a random direction; every point is in camera 1's
// frustum and in front of camera 2 (depth > 0.5).
inline TwoViewProblem RandomTwoView(std::mt19937_64& rng, int num_points, double noise_px = 0,
                                    double baseline = 1.0, double max_rotation_deg = 30) {
  TwoViewProblem p;
  const Eigen::Vector3d axis = test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1}).normalized();
  const double angle = DegToRad(Uniform(rng, 0, max_rotation_deg));
  Eigen::Vector3d t = test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1});
  t = baseline * t.normalized();
  p.cam2_from_cam1 = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)), t);
  while (static_cast<int>(p.points_in_cam1.size()) < num_points) {
    const Eigen::Vector3d X = RandomPointInFrustum(rng);
    const Eigen::Vector3d X2 = p.cam2_from_cam1 * X;
    if (X2.z() < 0.5) continue;
    p.points_in_cam1.push_back(X);
    p.x1.push_back(Observe(rng, X, noise_px));
    p.x2.push_back(Observe(rng, X2, noise_px));
    p.rays1.push_back(p.x1.back().homogeneous().normalized());
    p.rays2.push_back(p.x2.back().homogeneous().normalized());
  }
  return p;
}

struct AbsolutePoseProblem {
  Rigid3d cam_from_world;
  std::vector<Eigen::Vector3d> points3D_in_world;
  std::vector<Eigen::Vector2d> x;            // normalized coordinates
  std::vector<Eigen::Vector3d> rays_in_cam;  // unit
};

// Points in the camera frustum, mapped to the world by a random pose. With
// planar, the points lie on a random plane through the frustum.
inline AbsolutePoseProblem RandomAbsolutePose(std::mt19937_64& rng, int num_points, double noise_px = 0,
                                              bool planar = false) {
  AbsolutePoseProblem p;
  p.cam_from_world = RandomRigid3d(rng, 5.0);
  const Rigid3d world_from_cam = p.cam_from_world.Inverse();
  // A plane through a point at depth 5 with a normal within 60 deg of the axis.
  const Eigen::Vector2d normal_xy = UniformVector2(rng, {-0.9, -0.9}, {0.9, 0.9});
  Eigen::Vector3d normal(normal_xy.x(), normal_xy.y(), 1.0);
  normal.normalize();
  const Eigen::Vector3d on_plane(0, 0, Uniform(rng, 3, 7));
  while (static_cast<int>(p.points3D_in_world.size()) < num_points) {
    Eigen::Vector3d X = RandomPointInFrustum(rng);
    if (planar) {
      // Intersect the ray of X with the plane.
      const double s = normal.dot(on_plane) / normal.dot(X);
      X = s * X;
      if (!(X.z() > 1 && X.z() < 10)) continue;
    }
    p.points3D_in_world.push_back(world_from_cam * X);
    p.x.push_back(Observe(rng, X, noise_px));
    p.rays_in_cam.push_back(p.x.back().homogeneous().normalized());
  }
  return p;
}

// Distance between matrices up to scale and sign: both scaled to unit
// Frobenius norm.
template <typename Derived1, typename Derived2>
double ProjectiveDistance(const Eigen::MatrixBase<Derived1>& A, const Eigen::MatrixBase<Derived2>& B) {
  const auto a = A / A.norm();
  const auto b = B / B.norm();
  return std::min((a - b).norm(), (a + b).norm());
}

// Pose error: rotation angle in degrees; translation as distance (or as
// direction angle in degrees for scale-free two-view poses).
inline double PoseDistance(const Rigid3d& a, const Rigid3d& b) {
  return DegToRad(RotationErrorDeg(a.rotation, b.rotation)) + (a.translation - b.translation).norm() /
                                                                 std::max(1.0, b.translation.norm());
}

inline double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Prints a rate line that the bench / docs quote.
inline void PrintRate(const std::string& what, int found, int total) {
  std::printf("[rate] %s: %d / %d = %.4f%%\n", what.c_str(), found, total, 100.0 * found / total);
}

}  // namespace mvg::test
