#include "lib/robust/estimators.h"

#include <algorithm>
#include <array>
#include <limits>

#include "lib/solvers/essential.h"
#include "lib/solvers/fundamental.h"
#include "lib/solvers/homography.h"
#include "lib/solvers/pose.h"

namespace mvg {
namespace {

constexpr double kMax = std::numeric_limits<double>::max();

inline double SampsonSquared(const Eigen::Matrix3d& M, double u1, double v1, double u2,
                             double v2) {
  const double Mx1_0 = M(0, 0) * u1 + M(0, 1) * v1 + M(0, 2);
  const double Mx1_1 = M(1, 0) * u1 + M(1, 1) * v1 + M(1, 2);
  const double Mx1_2 = M(2, 0) * u1 + M(2, 1) * v1 + M(2, 2);
  const double Mtx2_0 = M(0, 0) * u2 + M(1, 0) * v2 + M(2, 0);
  const double Mtx2_1 = M(0, 1) * u2 + M(1, 1) * v2 + M(2, 1);
  const double c = u2 * Mx1_0 + v2 * Mx1_1 + Mx1_2;
  const double denom = Mx1_0 * Mx1_0 + Mx1_1 * Mx1_1 + Mtx2_0 * Mtx2_0 + Mtx2_1 * Mtx2_1;
  if (!(denom > 0)) return kMax;
  return c * c / denom;
}

}  // namespace

void SampsonSquaredErrors(const std::vector<Eigen::Vector2d>& points1,
                          const std::vector<Eigen::Vector2d>& points2, const Eigen::Matrix3d& M,
                          std::vector<double>* residuals) {
  residuals->resize(points1.size());
  for (size_t i = 0; i < points1.size(); ++i) {
    (*residuals)[i] = SampsonSquared(M, points1[i].x(), points1[i].y(), points2[i].x(),
                                     points2[i].y());
  }
}

void SampsonSquaredErrors(const std::vector<Eigen::Vector3d>& rays1,
                          const std::vector<Eigen::Vector3d>& rays2, const Eigen::Matrix3d& M,
                          std::vector<double>* residuals) {
  residuals->resize(rays1.size());
  for (size_t i = 0; i < rays1.size(); ++i) {
    const Eigen::Vector3d& r1 = rays1[i];
    const Eigen::Vector3d& r2 = rays2[i];
    if (!(r1.z() > 0) || !(r2.z() > 0)) {
      (*residuals)[i] = kMax;
      continue;
    }
    const double inv_z1 = 1 / r1.z(), inv_z2 = 1 / r2.z();
    (*residuals)[i] =
        SampsonSquared(M, r1.x() * inv_z1, r1.y() * inv_z1, r2.x() * inv_z2, r2.y() * inv_z2);
  }
}

namespace {

// Checks the running score every kBlock data, so the early exit costs
// nothing measurable.
constexpr size_t kBlock = 32;

// MSAC over n data: each squared residual r(i) adds min(r, max_residual) to
// the score and counts as an inlier when r <= max_residual; stops once the
// score reaches score_to_beat (the candidate can no longer win).
template <typename Residual>
double MsacScore(size_t n, const Residual& residual, double max_residual, double score_to_beat,
                 size_t* num_inliers) {
  double score = 0;
  size_t inliers = 0;
  for (size_t begin = 0; begin < n; begin += kBlock) {
    const size_t end = std::min(n, begin + kBlock);
    // Branch-free: at 50% outliers an inlier test as a branch is a coin
    // flip the predictor loses half the time.
    for (size_t i = begin; i < end; ++i) {
      const double r = residual(i);
      inliers += r <= max_residual;
      score += std::min(r, max_residual);
    }
    if (score >= score_to_beat) break;
  }
  *num_inliers = inliers;
  return score;
}

}  // namespace

double SampsonScore(const std::vector<Eigen::Vector3d>& rays1, const std::vector<Eigen::Vector3d>& rays2,
                    const Eigen::Matrix3d& M, double max_residual, double score_to_beat, size_t* num_inliers) {
  const auto residual = [&](size_t i) {
    const Eigen::Vector3d& r1 = rays1[i];
    const Eigen::Vector3d& r2 = rays2[i];
    if (r1.z() == 1 && r2.z() == 1) {
      // Camera::CamFromImg's (u, v, 1): no division needed.
      return SampsonSquared(M, r1.x(), r1.y(), r2.x(), r2.y());
    }
    if (r1.z() > 0 && r2.z() > 0) {
      const double inv_z1 = 1 / r1.z(), inv_z2 = 1 / r2.z();
      return SampsonSquared(M, r1.x() * inv_z1, r1.y() * inv_z1, r2.x() * inv_z2, r2.y() * inv_z2);
    }
    return kMax;
  };
  return MsacScore(rays1.size(), residual, max_residual, score_to_beat, num_inliers);
}

double SampsonScore(const std::vector<Eigen::Vector2d>& points1, const std::vector<Eigen::Vector2d>& points2,
                    const Eigen::Matrix3d& M, double max_residual, double score_to_beat, size_t* num_inliers) {
  const auto residual = [&](size_t i) {
    return SampsonSquared(M, points1[i].x(), points1[i].y(), points2[i].x(), points2[i].y());
  };
  return MsacScore(points1.size(), residual, max_residual, score_to_beat, num_inliers);
}

double HomographyScore(const std::vector<Eigen::Vector2d>& points1, const std::vector<Eigen::Vector2d>& points2,
                       const Eigen::Matrix3d& H, double max_residual, double score_to_beat, size_t* num_inliers) {
  const auto residual = [&](size_t i) {
    const double u = points1[i].x(), v = points1[i].y();
    const double w = H(2, 0) * u + H(2, 1) * v + H(2, 2);
    if (w == 0) return kMax;
    const double inv_w = 1 / w;
    const double du = (H(0, 0) * u + H(0, 1) * v + H(0, 2)) * inv_w - points2[i].x();
    const double dv = (H(1, 0) * u + H(1, 1) * v + H(1, 2)) * inv_w - points2[i].y();
    return du * du + dv * dv;
  };
  return MsacScore(points1.size(), residual, max_residual, score_to_beat, num_inliers);
}

double PnPScore(const std::vector<Eigen::Vector3d>& rays_in_cam, const std::vector<Eigen::Vector3d>& points3D_in_world,
                const Rigid3d& cam_from_world, double max_residual, double score_to_beat, size_t* num_inliers) {
  const Eigen::Matrix3d R = cam_from_world.rotation.toRotationMatrix();
  const Eigen::Vector3d& t = cam_from_world.translation;
  const auto residual = [&](size_t i) {
    const Eigen::Vector3d p = R * points3D_in_world[i] + t;
    const Eigen::Vector3d& ray = rays_in_cam[i];
    if (!(p.z() > 1e-12 && ray.z() > 0)) return kMax;
    const double inv_pz = 1 / p.z(), inv_rz = 1 / ray.z();
    const double du = p.x() * inv_pz - ray.x() * inv_rz;
    const double dv = p.y() * inv_pz - ray.y() * inv_rz;
    return du * du + dv * dv;
  };
  return MsacScore(rays_in_cam.size(), residual, max_residual, score_to_beat, num_inliers);
}

void EssentialMatrix5PointEstimator::Estimate(const std::vector<X_t>& rays1,
                                              const std::vector<Y_t>& rays2,
                                              std::vector<M_t>* Es) {
  EssentialMatrix5Point(rays1, rays2, Es);
}

void EssentialMatrix8PointEstimator::Estimate(const std::vector<X_t>& rays1,
                                              const std::vector<Y_t>& rays2,
                                              std::vector<M_t>* Es) {
  EssentialMatrix8Point(rays1, rays2, Es);
}

void FundamentalMatrix7PointEstimator::Estimate(const std::vector<X_t>& points1,
                                                const std::vector<Y_t>& points2,
                                                std::vector<M_t>* Fs) {
  FundamentalMatrix7Point(points1, points2, Fs);
}

void FundamentalMatrix8PointEstimator::Estimate(const std::vector<X_t>& points1,
                                                const std::vector<Y_t>& points2,
                                                std::vector<M_t>* Fs) {
  FundamentalMatrix8Point(points1, points2, Fs);
}

void HomographyEstimator::Estimate(const std::vector<X_t>& points1,
                                   const std::vector<Y_t>& points2, std::vector<M_t>* Hs) {
  Homography4Point(points1, points2, Hs);
}

void HomographyEstimator::Residuals(const std::vector<X_t>& points1,
                                    const std::vector<Y_t>& points2, const M_t& H,
                                    std::vector<double>* residuals) {
  residuals->resize(points1.size());
  for (size_t i = 0; i < points1.size(); ++i) {
    const double u = points1[i].x(), v = points1[i].y();
    const double w = H(2, 0) * u + H(2, 1) * v + H(2, 2);
    if (w == 0) {
      (*residuals)[i] = kMax;
      continue;
    }
    const double inv_w = 1 / w;
    const double du = (H(0, 0) * u + H(0, 1) * v + H(0, 2)) * inv_w - points2[i].x();
    const double dv = (H(1, 0) * u + H(1, 1) * v + H(1, 2)) * inv_w - points2[i].y();
    (*residuals)[i] = du * du + dv * dv;
  }
}

void PnPSquaredErrors(const std::vector<Eigen::Vector3d>& rays_in_cam,
                      const std::vector<Eigen::Vector3d>& points3D_in_world,
                      const Rigid3d& cam_from_world, std::vector<double>* residuals) {
  residuals->resize(rays_in_cam.size());
  const Eigen::Matrix3d R = cam_from_world.rotation.toRotationMatrix();
  const Eigen::Vector3d& t = cam_from_world.translation;
  for (size_t i = 0; i < rays_in_cam.size(); ++i) {
    const Eigen::Vector3d p = R * points3D_in_world[i] + t;
    const Eigen::Vector3d& ray = rays_in_cam[i];
    if (!(p.z() > 1e-12) || !(ray.z() > 0)) {
      (*residuals)[i] = kMax;
      continue;
    }
    const double inv_pz = 1 / p.z(), inv_rz = 1 / ray.z();
    const double du = p.x() * inv_pz - ray.x() * inv_rz;
    const double dv = p.y() * inv_pz - ray.y() * inv_rz;
    (*residuals)[i] = du * du + dv * dv;
  }
}

void P3PEstimator::Estimate(const std::vector<X_t>& rays_in_cam,
                            const std::vector<Y_t>& points3D_in_world,
                            std::vector<M_t>* cams_from_world) {
  const std::array<Eigen::Vector3d, 3> rays = {rays_in_cam[0], rays_in_cam[1], rays_in_cam[2]};
  const std::array<Eigen::Vector3d, 3> points = {points3D_in_world[0], points3D_in_world[1],
                                                 points3D_in_world[2]};
  P3P(rays, points, cams_from_world);
}

void EPnPEstimator::Estimate(const std::vector<X_t>& rays_in_cam,
                             const std::vector<Y_t>& points3D_in_world,
                             std::vector<M_t>* cams_from_world) {
  EPnP(rays_in_cam, points3D_in_world, cams_from_world);
}

void DltPnPEstimator::Estimate(const std::vector<X_t>& rays_in_cam,
                               const std::vector<Y_t>& points3D_in_world,
                               std::vector<M_t>* cams_from_world) {
  DltPnP(rays_in_cam, points3D_in_world, cams_from_world);
}

}  // namespace mvg
