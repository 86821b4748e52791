#include "lib/geometry/rotation.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace mvg {

Eigen::Matrix3d CrossMatrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v(2), v(1), v(2), 0, -v(0), -v(1), v(0), 0;
  return m;
}

Eigen::Matrix3d RotationFromAngleAxis(const Eigen::Vector3d& angle_axis) {
  const double theta2 = angle_axis.squaredNorm();
  if (theta2 < 1e-20) {
    // First order: R = I + [w]_x, accurate to O(theta^2).
    return Eigen::Matrix3d::Identity() + CrossMatrix(angle_axis);
  }
  const double theta = std::sqrt(theta2);
  return Eigen::AngleAxisd(theta, angle_axis / theta).toRotationMatrix();
}

Eigen::Vector3d AngleAxisFromRotation(const Eigen::Matrix3d& rotation) {
  const Eigen::AngleAxisd aa(Eigen::Quaterniond(rotation).normalized());
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

double RotationErrorDeg(const Eigen::Quaterniond& q1, const Eigen::Quaterniond& q2) {
  // Sign-invariant (q and -q are one rotation), and atan2 rather than acos so
  // that angles of 1e-9 rad are not rounded to zero.
  const Eigen::Quaterniond q12 = q1.normalized().conjugate() * q2.normalized();
  return RadToDeg(2.0 * std::atan2(q12.vec().norm(), std::abs(q12.w())));
}

double RotationErrorDeg(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2) {
  return RotationErrorDeg(Eigen::Quaterniond(R1), Eigen::Quaterniond(R2));
}

double AngleBetweenDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (na == 0 || nb == 0) return 0;
  // atan2 of |a x b| and a.b is accurate at small and large angles alike.
  return RadToDeg(std::atan2(a.cross(b).norm(), a.dot(b)));
}

}  // namespace mvg
