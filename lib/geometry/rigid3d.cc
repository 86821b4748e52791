#include "lib/geometry/rigid3d.h"

#include <Eigen/SVD>

namespace mvg {

Rigid3d Rigid3d::Inverse() const {
  const Eigen::Quaterniond a_from_b_rotation = rotation.inverse();
  return Rigid3d(a_from_b_rotation, a_from_b_rotation * -translation);
}

Eigen::Matrix3x4d Rigid3d::ToMatrix() const {
  Eigen::Matrix3x4d matrix;
  matrix.leftCols<3>() = rotation.toRotationMatrix();
  matrix.col(3) = translation;
  return matrix;
}

Rigid3d Rigid3d::FromMatrix(const Eigen::Matrix3x4d& b_from_a) {
  Eigen::Quaterniond rotation(Eigen::Matrix3d(b_from_a.leftCols<3>()));
  rotation.normalize();
  return Rigid3d(rotation, b_from_a.col(3));
}

bool Rigid3d::AllFinite() const {
  return rotation.coeffs().allFinite() && translation.allFinite();
}

Sim3d Sim3d::Inverse() const {
  const Eigen::Quaterniond a_from_b_rotation = rotation.inverse();
  const double inv_scale = 1.0 / scale;
  return Sim3d(inv_scale, a_from_b_rotation, -inv_scale * (a_from_b_rotation * translation));
}

Eigen::Matrix3x4d Sim3d::ToMatrix() const {
  Eigen::Matrix3x4d matrix;
  matrix.leftCols<3>() = scale * rotation.toRotationMatrix();
  matrix.col(3) = translation;
  return matrix;
}

Rigid3d Sim3d::TransformCamFromWorld(const Rigid3d& cam_from_a) const {
  // cam_from_b = cam_from_a * a_from_b, with the scale moved into the
  // translation: x_in_cam = R_c (R^T (x_b - t) / s) + t_c, scaled by s.
  const Eigen::Quaterniond rotation_b = (cam_from_a.rotation * rotation.inverse()).normalized();
  const Eigen::Vector3d translation_b = scale * cam_from_a.translation - rotation_b * translation;
  return Rigid3d(rotation_b, translation_b);
}

bool EstimateSim3d(const Eigen::Matrix3Xd& points_in_a, const Eigen::Matrix3Xd& points_in_b,
                   Sim3d* b_from_a) {
  const Eigen::Index n = points_in_a.cols();
  if (n < 3 || points_in_b.cols() != n || !points_in_a.allFinite() || !points_in_b.allFinite()) {
    return false;
  }
  const Eigen::Vector3d mean_a = points_in_a.rowwise().mean();
  const Eigen::Vector3d mean_b = points_in_b.rowwise().mean();
  const Eigen::Matrix3Xd centered_a = points_in_a.colwise() - mean_a;
  const Eigen::Matrix3Xd centered_b = points_in_b.colwise() - mean_b;
  const double var_a = centered_a.squaredNorm() / n;
  if (var_a <= 0) return false;
  const Eigen::Matrix3d cov = centered_b * centered_a.transpose() / n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  // Collinear points leave the rotation about their line undetermined.
  if (sv(1) <= 1e-12 * sv(0)) return false;
  Eigen::Vector3d d = Eigen::Vector3d::Ones();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2) = -1;
  const Eigen::Matrix3d rotation = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  const double scale = sv.dot(d) / var_a;
  b_from_a->scale = scale;
  b_from_a->rotation = Eigen::Quaterniond(rotation).normalized();
  b_from_a->translation = mean_b - scale * (rotation * mean_a);
  return true;
}

}  // namespace mvg
