// Estimator adaptors for LoRansac (see ransac.h): each wraps a solver of
// lib/solvers and defines the squared residual that RANSAC thresholds.
//
// Calibrated estimators take rays (normalized image coordinates [x, y, 1] or
// any positive multiple with z > 0); their residuals live on the normalized
// image plane, so thresholds are pixels / focal length
// (Camera::ImgToNormalizedThreshold). Uncalibrated ones take pixels.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "lib/geometry/rigid3d.h"

namespace mvg {

// Squared Sampson distance of x2^T M x1 = 0 for homogeneous x1 = [p1, 1],
// x2 = [p2, 1]: (x2^T M x1)^2 / ((M x1)_1^2 + (M x1)_2^2 + (M^T x2)_1^2 +
// (M^T x2)_2^2). Hartley & Zisserman, 2nd ed., 11.4.3. For a degenerate
// denominator (0) the residual is +max so the datum counts as an outlier.
void SampsonSquaredErrors(const std::vector<Eigen::Vector2d>& points1,
                          const std::vector<Eigen::Vector2d>& points2, const Eigen::Matrix3d& M,
                          std::vector<double>* residuals);
// The same for rays, each first divided by its z (rays with z <= 0 give +max).
void SampsonSquaredErrors(const std::vector<Eigen::Vector3d>& rays1,
                          const std::vector<Eigen::Vector3d>& rays2, const Eigen::Matrix3d& M,
                          std::vector<double>* residuals);

// MSAC score sum_i min(r_i^2, max_residual) of the Sampson errors, stopping
// (returning the partial sum, >= score_to_beat) as soon as it reaches
// score_to_beat; *num_inliers counts r_i^2 <= max_residual.
double SampsonScore(const std::vector<Eigen::Vector3d>& rays1, const std::vector<Eigen::Vector3d>& rays2,
                    const Eigen::Matrix3d& M, double max_residual, double score_to_beat, size_t* num_inliers);
double SampsonScore(const std::vector<Eigen::Vector2d>& points1, const std::vector<Eigen::Vector2d>& points2,
                    const Eigen::Matrix3d& M, double max_residual, double score_to_beat, size_t* num_inliers);
// The same for the homography transfer error and PnPSquaredErrors.
double HomographyScore(const std::vector<Eigen::Vector2d>& points1, const std::vector<Eigen::Vector2d>& points2,
                       const Eigen::Matrix3d& H, double max_residual, double score_to_beat, size_t* num_inliers);
double PnPScore(const std::vector<Eigen::Vector3d>& rays_in_cam, const std::vector<Eigen::Vector3d>& points3D_in_world,
                const Rigid3d& cam_from_world, double max_residual, double score_to_beat, size_t* num_inliers);

// x2^T E x1 = 0, E = [t]_x R for cam2_from_cam1; 5-point minimal solver.
struct EssentialMatrix5PointEstimator {
  using X_t = Eigen::Vector3d;  // ray in camera 1
  using Y_t = Eigen::Vector3d;  // ray in camera 2
  using M_t = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 5;
  void Estimate(const std::vector<X_t>& rays1, const std::vector<Y_t>& rays2,
                std::vector<M_t>* Es);
  void Residuals(const std::vector<X_t>& rays1, const std::vector<Y_t>& rays2, const M_t& E,
                 std::vector<double>* residuals) {
    SampsonSquaredErrors(rays1, rays2, E, residuals);
  }
  double Score(const std::vector<X_t>& rays1, const std::vector<Y_t>& rays2, const M_t& E, double max_residual,
               double score_to_beat, size_t* num_inliers) {
    return SampsonScore(rays1, rays2, E, max_residual, score_to_beat, num_inliers);
  }
};

// Linear 8-point E on any N >= 8 rays (the usual local estimator).
struct EssentialMatrix8PointEstimator : EssentialMatrix5PointEstimator {
  static constexpr int kMinNumSamples = 8;
  void Estimate(const std::vector<X_t>& rays1, const std::vector<Y_t>& rays2,
                std::vector<M_t>* Es);
};

// x2^T F x1 = 0 in pixels; 7-point minimal solver (up to 3 solutions).
struct FundamentalMatrix7PointEstimator {
  using X_t = Eigen::Vector2d;
  using Y_t = Eigen::Vector2d;
  using M_t = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 7;
  void Estimate(const std::vector<X_t>& points1, const std::vector<Y_t>& points2,
                std::vector<M_t>* Fs);
  void Residuals(const std::vector<X_t>& points1, const std::vector<Y_t>& points2, const M_t& F,
                 std::vector<double>* residuals) {
    SampsonSquaredErrors(points1, points2, F, residuals);
  }
  double Score(const std::vector<X_t>& points1, const std::vector<Y_t>& points2, const M_t& F, double max_residual,
               double score_to_beat, size_t* num_inliers) {
    return SampsonScore(points1, points2, F, max_residual, score_to_beat, num_inliers);
  }
};

struct FundamentalMatrix8PointEstimator : FundamentalMatrix7PointEstimator {
  static constexpr int kMinNumSamples = 8;
  void Estimate(const std::vector<X_t>& points1, const std::vector<Y_t>& points2,
                std::vector<M_t>* Fs);
};

// x2 ~ H x1; residual |x2 - dehomog(H x1)|^2 (transfer error in image 2;
// points mapped to infinity give +max).
struct HomographyEstimator {
  using X_t = Eigen::Vector2d;
  using Y_t = Eigen::Vector2d;
  using M_t = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 4;
  void Estimate(const std::vector<X_t>& points1, const std::vector<Y_t>& points2,
                std::vector<M_t>* Hs);
  void Residuals(const std::vector<X_t>& points1, const std::vector<Y_t>& points2, const M_t& H,
                 std::vector<double>* residuals);
  double Score(const std::vector<X_t>& points1, const std::vector<Y_t>& points2, const M_t& H, double max_residual,
               double score_to_beat, size_t* num_inliers) {
    return HomographyScore(points1, points2, H, max_residual, score_to_beat, num_inliers);
  }
};

// Squared reprojection error on the normalized image plane of
// cam_from_world * X against ray / ray.z; +max for points with depth <= 0
// (cheirality) or rays with z <= 0.
void PnPSquaredErrors(const std::vector<Eigen::Vector3d>& rays_in_cam,
                      const std::vector<Eigen::Vector3d>& points3D_in_world,
                      const Rigid3d& cam_from_world, std::vector<double>* residuals);

// cam_from_world from rays and world points: P3P (Lambda Twist) minimal.
struct P3PEstimator {
  using X_t = Eigen::Vector3d;  // ray in camera
  using Y_t = Eigen::Vector3d;  // point in world
  using M_t = Rigid3d;          // cam_from_world
  static constexpr int kMinNumSamples = 3;
  void Estimate(const std::vector<X_t>& rays_in_cam, const std::vector<Y_t>& points3D_in_world,
                std::vector<M_t>* cams_from_world);
  void Residuals(const std::vector<X_t>& rays_in_cam, const std::vector<Y_t>& points3D_in_world,
                 const M_t& cam_from_world, std::vector<double>* residuals) {
    PnPSquaredErrors(rays_in_cam, points3D_in_world, cam_from_world, residuals);
  }
  double Score(const std::vector<X_t>& rays_in_cam, const std::vector<Y_t>& points3D_in_world,
               const M_t& cam_from_world, double max_residual, double score_to_beat, size_t* num_inliers) {
    return PnPScore(rays_in_cam, points3D_in_world, cam_from_world, max_residual, score_to_beat, num_inliers);
  }
};

// EPnP on N >= 4 (minimal sample of 4, or local estimator on the inliers).
struct EPnPEstimator : P3PEstimator {
  static constexpr int kMinNumSamples = 4;
  void Estimate(const std::vector<X_t>& rays_in_cam, const std::vector<Y_t>& points3D_in_world,
                std::vector<M_t>* cams_from_world);
};

// Linear DLT PnP on N >= 6.
struct DltPnPEstimator : P3PEstimator {
  static constexpr int kMinNumSamples = 6;
  void Estimate(const std::vector<X_t>& rays_in_cam, const std::vector<Y_t>& points3D_in_world,
                std::vector<M_t>* cams_from_world);
};

}  // namespace mvg
