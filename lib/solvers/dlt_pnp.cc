// Linear DLT PnP (lib/solvers/pose.h).
#include "lib/solvers/pose.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

#include "lib/geometry/rotation.h"
#include "lib/solvers/linear_internal.h"

namespace mvg {

using solvers_internal::AllFinite;

int DltPnP(const std::vector<Eigen::Vector3d>& rays_in_cam,
           const std::vector<Eigen::Vector3d>& points3D_in_world,
           std::vector<Rigid3d>* cams_from_world) {
  cams_from_world->clear();
  const size_t n = points3D_in_world.size();
  if (n < 6 || rays_in_cam.size() != n) return 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& X : points3D_in_world) centroid += X;
  centroid /= n;
  double mean_dist = 0;
  for (const auto& X : points3D_in_world) mean_dist += (X - centroid).norm();
  mean_dist /= n;
  if (!std::isfinite(mean_dist) || !(mean_dist > 1e-12 * (1 + centroid.norm()))) return 0;
  const double scale = std::sqrt(3.0) / mean_dist;
  solvers_internal::RowQR<12> qr;
  for (size_t i = 0; i < n; ++i) {
    if (!AllFinite(rays_in_cam[i]) || !(rays_in_cam[i].squaredNorm() > 0)) return 0;
    Eigen::Vector3d b1, b2;
    solvers_internal::TangentBasis(rays_in_cam[i], &b1, &b2);
    const Eigen::Vector4d Xh = (scale * (points3D_in_world[i] - centroid)).homogeneous();
    Eigen::Matrix<double, 1, 12> r1, r2;
    for (int k = 0; k < 3; ++k) {
      r1.segment<4>(4 * k) = b1(k) * Xh.transpose();
      r2.segment<4>(4 * k) = b2(k) * Xh.transpose();
    }
    qr.AddRow(r1);
    qr.AddRow(r2);
  }
  Eigen::Matrix<double, 12, 1> p;
  if (!qr.NullVector(&p)) return 0;
  Eigen::Matrix3x4d P;
  P << p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), p(8), p(9), p(10), p(11);
  // P [scale (X - c); 1] ~ R X + t: M = scale * P_3x3 = k R, t = (p4 - M c) / k.
  const Eigen::Matrix3d M = scale * P.leftCols<3>();
  Eigen::Vector3d p4 = P.col(3) - M * centroid;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M);
  double k = svd.singularValues().mean();
  if (!(k > 0)) return 0;
  if (M.determinant() < 0) k = -k;
  const Eigen::Matrix3d R = ProjectToRotation(M / k);
  const Eigen::Vector3d t = p4 / k;
  Rigid3d cam_from_world(Eigen::Quaterniond(R).normalized(), t);
  if (!cam_from_world.AllFinite()) return 0;
  cams_from_world->push_back(cam_from_world);
  return 1;
}

}  // namespace mvg
