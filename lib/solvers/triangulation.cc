#include "lib/solvers/triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

#include "lib/geometry/rotation.h"
#include "lib/solvers/linear_internal.h"

namespace mvg {

using solvers_internal::AllFinite;

namespace {

// Smallest-eigenvalue eigenvector of the symmetric 4x4 A^T A, the
// homogeneous DLT point. Instead of a full eigen-decomposition: the
// inhomogeneous solution (X4 = 1) of the normal equations as the start, then
// two steps of inverse iteration with (A^T A + mu I), which converge to the
// same eigenvector (a shift changes eigenvalues, not eigenvectors) at the
// rate (l1 + mu) / (l2 + mu), i.e. immediately for a well-posed point.
// Rejected when the 3x3 block is (nearly) singular: parallel rays, a point at
// infinity, or coincident camera centres, where the point is undetermined.
bool PointFromNormalMatrix(const Eigen::Matrix4d& AtA, Eigen::Vector3d* point3D) {
  if (!AllFinite(AtA)) return false;
  const Eigen::Matrix3d B = AtA.topLeftCorner<3, 3>();
  const double tr = B.trace();
  const double det = B.determinant();
  if (!(tr > 0) || !(det > 1e-14 * tr * tr * tr)) return false;
  Eigen::Vector4d X;
  X.head<3>() = B.inverse() * -AtA.topRightCorner<3, 1>();
  X(3) = 1.0;
  X.normalize();
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(AtA + Eigen::Matrix4d::Identity() * (1e-12 * AtA.trace()));
  for (int it = 0; it < 2; ++it) {
    const Eigen::Vector4d next = ldlt.solve(X);
    const double n = next.norm();
    if (!(n > 0) || !std::isfinite(n)) break;
    X = next / n;
  }
  if (!(std::abs(X(3)) > 1e-12)) return false;
  const Eigen::Vector3d p = X.head<3>() / X(3);
  if (!AllFinite(p)) return false;
  *point3D = p;
  return true;
}

}  // namespace

bool TriangulateDlt(const std::vector<Eigen::Matrix3x4d>& cams_from_world,
                    const std::vector<Eigen::Vector2d>& points, Eigen::Vector3d* point3D_in_world) {
  const size_t n = cams_from_world.size();
  if (n < 2 || points.size() != n) return false;
  Eigen::Matrix4d AtA = Eigen::Matrix4d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Matrix3x4d& P = cams_from_world[i];
    const Eigen::RowVector4d r1 = points[i](0) * P.row(2) - P.row(0);
    const Eigen::RowVector4d r2 = points[i](1) * P.row(2) - P.row(1);
    const double n1 = r1.squaredNorm(), n2 = r2.squaredNorm();
    if (!(n1 > 0) || !(n2 > 0)) return false;
    AtA.noalias() += r1.transpose() * r1 / n1;
    AtA.noalias() += r2.transpose() * r2 / n2;
  }
  return PointFromNormalMatrix(AtA, point3D_in_world);
}

bool TriangulateMidpoint(const std::vector<Eigen::Matrix3x4d>& cams_from_world,
                         const std::vector<Eigen::Vector2d>& points, Eigen::Vector3d* point3D_in_world) {
  const size_t n = cams_from_world.size();
  if (n < 2 || points.size() != n) return false;
  // sum_i (I - d_i d_i^T) (X - c_i) = 0.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Matrix3d Rt = cams_from_world[i].leftCols<3>().transpose();
    const Eigen::Vector3d center = -Rt * cams_from_world[i].col(3);
    const Eigen::Vector3d d = (Rt * points[i].homogeneous()).normalized();
    const Eigen::Matrix3d Pi = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += Pi;
    b += Pi * center;
  }
  if (!AllFinite(A) || !AllFinite(b)) return false;
  // Parallel rays make A singular along the common direction.
  // det A ~ (smallest eigenvalue) * tr^2; for two views det A = 2 sin^2 of
  // the angle between the rays.
  const double tr = A.trace();
  if (!(A.determinant() > 1e-12 * tr * tr * tr)) return false;
  const Eigen::Vector3d X = A.ldlt().solve(b);
  if (!AllFinite(X)) return false;
  *point3D_in_world = X;
  return true;
}

bool TriangulateOptimal(const Eigen::Matrix3x4d& cam1_from_world,
                        const Eigen::Matrix3x4d& cam2_from_world, const Eigen::Vector2d& p1,
                        const Eigen::Vector2d& p2, Eigen::Vector3d* point3D_in_world) {
  if (!AllFinite(cam1_from_world) || !AllFinite(cam2_from_world) || !AllFinite(p1) || !AllFinite(p2)) {
    return false;
  }
  // cam2_from_cam1 and E with x2^T E x1 = 0.
  const Eigen::Matrix3d R1 = cam1_from_world.leftCols<3>(), R2 = cam2_from_world.leftCols<3>();
  const Eigen::Matrix3d R = R2 * R1.transpose();
  const Eigen::Vector3d t = cam2_from_world.col(3) - R * cam1_from_world.col(3);
  const Eigen::Matrix3d E = CrossMatrix(t) * R;
  if (!(E.norm() > 1e-15)) return false;
  // Lindstrom's niter2 with x = x2, x' = x1 (his constraint x^T E x' = 0).
  Eigen::Vector3d x = p2.homogeneous(), xp = p1.homogeneous();
  const Eigen::Matrix2d Et = E.topLeftCorner<2, 2>();
  Eigen::Vector2d n = (E * xp).head<2>();
  Eigen::Vector2d np = (E.transpose() * x).head<2>();
  const double a = n.dot(Et * np);
  const double b = 0.5 * (n.squaredNorm() + np.squaredNorm());
  const double c = x.dot(E * xp);
  const double d = std::sqrt(std::max(b * b - a * c, 0.0));
  if (!(b + d > 0)) return false;
  double lambda = c / (b + d);
  Eigen::Vector2d dx = lambda * n, dxp = lambda * np;
  n -= Et * dxp;
  np -= Et.transpose() * dx;
  const double nn = n.squaredNorm() + np.squaredNorm();
  if (nn > 0) lambda *= 2 * d / nn;
  dx = lambda * n;
  dxp = lambda * np;
  x.head<2>() -= dx;
  xp.head<2>() -= dxp;
  // The corrected rays intersect exactly; the midpoint is that intersection
  // (two-view midpoint inline: no vectors, no allocation).
  const Eigen::Vector3d c1 = -R1.transpose() * cam1_from_world.col(3);
  const Eigen::Vector3d c2 = -R2.transpose() * cam2_from_world.col(3);
  const Eigen::Vector3d d1 = (R1.transpose() * xp).normalized();
  const Eigen::Vector3d d2 = (R2.transpose() * x).normalized();
  const Eigen::Matrix3d A = 2 * Eigen::Matrix3d::Identity() - d1 * d1.transpose() - d2 * d2.transpose();
  const Eigen::Vector3d rhs = (Eigen::Matrix3d::Identity() - d1 * d1.transpose()) * c1 +
                            (Eigen::Matrix3d::Identity() - d2 * d2.transpose()) * c2;
  const double tr = A.trace();
  if (!(A.determinant() > 1e-12 * tr * tr * tr)) return false;
  const Eigen::Vector3d X = A.ldlt().solve(rhs);
  if (!AllFinite(X)) return false;
  *point3D_in_world = X;
  return true;
}

double TriangulationAngleDeg(const Eigen::Vector3d& center1_in_world,
                             const Eigen::Vector3d& center2_in_world,
                             const Eigen::Vector3d& point3D_in_world) {
  return AngleBetweenDeg(center1_in_world - point3D_in_world, center2_in_world - point3D_in_world);
}

bool HasPositiveDepth(const std::vector<Eigen::Matrix3x4d>& cams_from_world,
                      const Eigen::Vector3d& point3D_in_world, double min_depth) {
  if (!AllFinite(point3D_in_world)) return false;
  for (const auto& P : cams_from_world) {
    const double depth = P.row(2).dot(point3D_in_world.homogeneous());
    if (!(depth > min_depth)) return false;
  }
  return true;
}

}  // namespace mvg
