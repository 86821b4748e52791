// Rotation helpers shared by solvers, refiners and tests.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mvg {

// [v]_x with [v]_x w = v x w.
Eigen::Matrix3d CrossMatrix(const Eigen::Vector3d& v);

// Rotation from an angle-axis vector (angle = norm, radians); exact near zero.
Eigen::Matrix3d RotationFromAngleAxis(const Eigen::Vector3d& angle_axis);
Eigen::Vector3d AngleAxisFromRotation(const Eigen::Matrix3d& rotation);

// The rotation nearest to M in the Frobenius norm (SVD with det +1).
Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& M);

// Angle in degrees of R1^T R2, i.e. the geodesic distance between rotations.
double RotationErrorDeg(const Eigen::Quaterniond& q1, const Eigen::Quaterniond& q2);
double RotationErrorDeg(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2);

// Angle in degrees between two directions (0 when either is zero-length).
double AngleBetweenDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

inline double DegToRad(double deg) { return deg * 0.017453292519943295; }
inline double RadToDeg(double rad) { return rad * 57.29577951308232; }

}  // namespace mvg
