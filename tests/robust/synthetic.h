// Synthetic two-view and PnP problems with known answers for the robust,
// two-view and comparison tests and the benchmark: points in front of the
// cameras, Gaussian pixel noise, and a given fraction of outliers (random
// keypoints anywhere in the image).
#pragma once

#include <Eigen/Core>
#include <random>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"
#include "lib/geometry/rotation.h"
#include "lib/scene/two_view_geometry.h"
#include "tests/test_util.h"

namespace mvg::synthetic {

using test::Uniform;

// Draws two standard normals whatever sigma_px (zero included), in a fixed
// order, so that a problem regenerated without noise has the same geometry.
inline Eigen::Vector2d PixelNoise(std::mt19937_64& rng, double sigma_px) {
  std::normal_distribution<double> n(0, 1);
  const double dx = n(rng);
  const double dy = n(rng);
  return sigma_px * Eigen::Vector2d(dx, dy);
}

inline Eigen::Quaterniond SmallRotation(std::mt19937_64& rng, double max_angle_deg) {
  const Eigen::Vector3d axis = test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1}).normalized();
  return Eigen::Quaterniond(RotationFromAngleAxis(axis * DegToRad(Uniform(rng, 0, max_angle_deg))));
}

struct TwoViewProblem {
  Camera camera1, camera2;
  Rigid3d cam2_from_cam1;  // |t| = 1.
  std::vector<Eigen::Vector2d> keypoints1, keypoints2;
  std::vector<FeatureMatch> matches;  // matches[i] = (i, i).
  std::vector<char> is_inlier;
};

// Two 640x480 cameras (SIMPLE_RADIAL with mild distortion), baseline 1 with
// points at depth 3..8, rotation up to 15 degrees.
inline TwoViewProblem MakeTwoViewProblem(std::mt19937_64& rng, int num_matches, double outlier_ratio,
                                         double noise_px) {
  TwoViewProblem problem;
  problem.camera1 = Camera::Create(1, CameraModelId::kSimpleRadial, 640, 480, {500, 320, 240, 0});
  problem.camera2 = Camera::Create(2, CameraModelId::kSimpleRadial, 640, 480, {520, 322, 238, 0});
  const Eigen::Vector3d t = test::UniformVector3(rng, {-1, -0.3, -0.3}, {1, 0.3, 0.3}).normalized();
  problem.cam2_from_cam1 = Rigid3d(SmallRotation(rng, 15), t);
  const int num_outliers = static_cast<int>(std::round(outlier_ratio * num_matches));
  while (static_cast<int>(problem.keypoints1.size()) < num_matches) {
    const bool inlier = static_cast<int>(problem.keypoints1.size()) >= num_outliers;
    Eigen::Vector2d k1, k2;
    if (inlier) {
      const Eigen::Vector2d xy1 = test::UniformVector2(rng, {0, 0}, {640, 480});
      const Eigen::Vector3d X1 = problem.camera1.CamFromImg(xy1) * Uniform(rng, 3, 8);
      const auto xy2 = problem.camera2.ImgFromCam(problem.cam2_from_cam1 * X1);
      if (!xy2 || xy2->x() < 0 || xy2->x() > 640 || xy2->y() < 0 || xy2->y() > 480) continue;
      k1 = xy1 + PixelNoise(rng, noise_px);
      k2 = *xy2 + PixelNoise(rng, noise_px);
    } else {
      k1 = test::UniformVector2(rng, {0, 0}, {640, 480});
      k2 = test::UniformVector2(rng, {0, 0}, {640, 480});
    }
    problem.matches.push_back({static_cast<uint32_t>(problem.keypoints1.size()),
                               static_cast<uint32_t>(problem.keypoints1.size())});
    problem.keypoints1.push_back(k1);
    problem.keypoints2.push_back(k2);
    problem.is_inlier.push_back(inlier);
  }
  // Shuffle so that outliers are not all first.
  std::vector<size_t> order(num_matches);
  for (int i = 0; i < num_matches; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  TwoViewProblem shuffled = problem;
  for (int i = 0; i < num_matches; ++i) {
    shuffled.keypoints1[i] = problem.keypoints1[order[i]];
    shuffled.keypoints2[i] = problem.keypoints2[order[i]];
    shuffled.is_inlier[i] = problem.is_inlier[order[i]];
  }
  return shuffled;
}

struct PnPProblem {
  Camera camera;
  Rigid3d cam_from_world;
  std::vector<Eigen::Vector2d> points2D;
  std::vector<Eigen::Vector3d> points3D;
  std::vector<char> is_inlier;
};

// A 640x480 PINHOLE camera (f = 500) at a random pose looking at points at
// depth 2..10; outliers are random pixels paired with true 3D points.
inline PnPProblem MakePnPProblem(std::mt19937_64& rng, int num_points, double outlier_ratio, double noise_px) {
  PnPProblem problem;
  problem.camera = Camera::Create(1, CameraModelId::kPinhole, 640, 480, {500, 500, 320, 240});
  const Eigen::Vector3d axis = test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1}).normalized();
  const Eigen::Vector3d translation = test::UniformVector3(rng, {-2, -2, -2}, {2, 2, 2});  // first: gcc's order
  problem.cam_from_world = Rigid3d(Eigen::Quaterniond(RotationFromAngleAxis(axis * Uniform(rng, 0, M_PI))), translation);
  const Rigid3d world_from_cam = problem.cam_from_world.Inverse();
  const int num_outliers = static_cast<int>(std::round(outlier_ratio * num_points));
  for (int i = 0; i < num_points; ++i) {
    const Eigen::Vector2d xy = test::UniformVector2(rng, {0, 0}, {640, 480});
    const Eigen::Vector3d X = world_from_cam * (problem.camera.CamFromImg(xy) * Uniform(rng, 2, 10));
    const bool inlier = i >= num_outliers;
    problem.points3D.push_back(X);
    problem.points2D.push_back(inlier ? Eigen::Vector2d(xy + PixelNoise(rng, noise_px))
                                      : test::UniformVector2(rng, {0, 0}, {640, 480}));
    problem.is_inlier.push_back(inlier);
  }
  return problem;
}

}  // namespace mvg::synthetic
