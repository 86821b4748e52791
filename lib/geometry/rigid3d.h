// Rigid and similarity transforms, named by the frames they connect.
//
// A transform is named b_from_a: x_in_b = b_from_a * x_in_a. Composition
// reads right to left: c_from_a = c_from_b * b_from_a.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace Eigen {
using Matrix3x4d = Matrix<double, 3, 4>;
}

namespace mvg {

// x_in_b = rotation * x_in_a + translation, with rotation a unit quaternion.
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : rotation(rotation), translation(translation) {}
  Rigid3d(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation)
      : rotation(rotation), translation(translation) {}

  // a_from_b for this b_from_a.
  Rigid3d Inverse() const;
  // [R | t], a 3x4 matrix acting on homogeneous points.
  Eigen::Matrix3x4d ToMatrix() const;
  // From [R | t]; R must be a rotation (it is orthonormalized via quaternion).
  static Rigid3d FromMatrix(const Eigen::Matrix3x4d& b_from_a);

  // The position of frame a's origin expressed in b is translation; the
  // position of frame b's origin in a (the "camera centre" for cam_from_world)
  // is -R^T t.
  Eigen::Vector3d OriginOfBInA() const { return rotation.inverse() * -translation; }

  bool AllFinite() const;
};

inline Eigen::Vector3d operator*(const Rigid3d& b_from_a, const Eigen::Vector3d& x_in_a) {
  return b_from_a.rotation * x_in_a + b_from_a.translation;
}
// c_from_a = c_from_b * b_from_a.
inline Rigid3d operator*(const Rigid3d& c_from_b, const Rigid3d& b_from_a) {
  return Rigid3d((c_from_b.rotation * b_from_a.rotation).normalized(),
                 c_from_b.rotation * b_from_a.translation + c_from_b.translation);
}

// x_in_b = scale * rotation * x_in_a + translation.
struct Sim3d {
  double scale = 1.0;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Sim3d() = default;
  Sim3d(double scale, const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : scale(scale), rotation(rotation), translation(translation) {}

  Sim3d Inverse() const;
  Eigen::Matrix3x4d ToMatrix() const;
  // Maps a rigid transform cam_from_a to cam_from_b, for this b_from_a: the
  // new camera sees the transformed scene exactly as the old one saw the old
  // scene, up to the scale of its translation.
  Rigid3d TransformCamFromWorld(const Rigid3d& cam_from_a) const;
};

inline Eigen::Vector3d operator*(const Sim3d& b_from_a, const Eigen::Vector3d& x_in_a) {
  return b_from_a.scale * (b_from_a.rotation * x_in_a) + b_from_a.translation;
}
inline Sim3d operator*(const Sim3d& c_from_b, const Sim3d& b_from_a) {
  return Sim3d(c_from_b.scale * b_from_a.scale,
               (c_from_b.rotation * b_from_a.rotation).normalized(),
               c_from_b.scale * (c_from_b.rotation * b_from_a.translation) +
                   c_from_b.translation);
}

// Umeyama's least-squares similarity b_from_a with points_in_b ~ b_from_a *
// points_in_a (columns are points). Returns false for fewer than 3 points or a
// degenerate (collinear) configuration.
// Reference: Umeyama, "Least-squares estimation of transformation parameters
// between two point patterns", PAMI 1991.
bool EstimateSim3d(const Eigen::Matrix3Xd& points_in_a, const Eigen::Matrix3Xd& points_in_b,
                   Sim3d* b_from_a);

}  // namespace mvg
