#include "lib/solvers/triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "lib/geometry/rotation.h"
#include "lib/solvers/linear_internal.h"

namespace mvg {

using solvers_internal::AllFinite;

namespace {

// Smallest-eigenvalue eigenvector of the symmetric 4x4 A^T A (upper
// triangle in S), the homogeneous DLT point. Instead of a full
// eigen-decomposition: the inhomogeneous solution (X4 = 1) of the normal
// equations as the start, then two steps of inverse iteration with
// C = A^T A + mu I, which converge to the same eigenvector (a shift changes
// eigenvalues, not eigenvectors) at the rate (l1 + mu) / (l2 + mu), i.e.
// immediately for a well-posed point. Both use one hand-written Cholesky
// factor L of C (Eigen's pivoting LDLT and its solves were 60% of the
// time): the last row of L is L11^-1 b, so the inhomogeneous solution is
// -L11^-T (that row). Rejected when the 3x3 block is (nearly) singular:
// parallel rays, a point at infinity, or coincident camera centres, where
// the point is undetermined.
bool PointFromNormalMatrix(const double S[4][4], Eigen::Vector3d* point3D) {
  const double tr3 = S[0][0] + S[1][1] + S[2][2];
  const double det3 = S[0][0] * (S[1][1] * S[2][2] - S[1][2] * S[1][2]) -
                      S[0][1] * (S[0][1] * S[2][2] - S[1][2] * S[0][2]) +
                      S[0][2] * (S[0][1] * S[1][2] - S[1][1] * S[0][2]);
  // Also false for NaN (every comparison with NaN fails).
  if (!(tr3 > 0) || !(det3 > 1e-14 * tr3 * tr3 * tr3) || !std::isfinite(det3) ||
      !std::isfinite(S[3][3] + S[0][3] + S[1][3] + S[2][3])) {
    return false;
  }
  const double mu = 1e-12 * (tr3 + S[3][3]);
  // C = L L^T, L lower triangular, l[i][j] for j <= i.
  double l[4][4], inv_diag[4];
  for (int j = 0; j < 4; ++j) {
    double d = S[j][j] + mu;
    for (int k = 0; k < j; ++k) d -= l[j][k] * l[j][k];
    if (j < 3 && !(d > 0)) return false;
    if (j == 3) {
      // C's smallest eigenvalue is ~mu on exact data: rounding can make the
      // last pivot vanish. The kernel of A^T A is then exactly the
      // inhomogeneous solution below (the 3x3 block is well conditioned).
      l[3][3] = d > 0 ? std::sqrt(d) : 0.0;
      inv_diag[3] = d > 0 ? 1.0 / l[3][3] : 0.0;
      break;
    }
    l[j][j] = std::sqrt(d);
    const double inv = 1.0 / l[j][j];
    inv_diag[j] = inv;
    for (int i = j + 1; i < 4; ++i) {
      double v = S[j][i];
      for (int k = 0; k < j; ++k) v -= l[i][k] * l[j][k];
      l[i][j] = v * inv;
    }
  }
  // Back substitution L^T x = y for the first three unknowns given x3.
  const auto back3 = [&l, &inv_diag](const double y[4], double x3, double x[4]) {
    x[3] = x3;
    for (int i = 2; i >= 0; --i) {
      double v = y[i];
      for (int k = i + 1; k < 4; ++k) v -= l[k][i] * x[k];
      x[i] = v * inv_diag[i];
    }
  };
  double X[4];
  {
    const double y[4] = {-l[3][0], -l[3][1], -l[3][2], 0.0};
    double x[4];
    // (B + mu I) x = -b: L11 z = -b has z = -l[3][0..2], then L11^T x = z
    // (back3 with x3 = 0 does exactly that).
    back3(y, 0.0, x);
    X[0] = x[0];
    X[1] = x[1];
    X[2] = x[2];
    X[3] = 1.0;
  }
  if (l[3][3] > 0) {
    for (int it = 0; it < 2; ++it) {
      // C x = X: L y = X, then L^T x = y.
      double y[4];
      for (int i = 0; i < 4; ++i) {
        double v = X[i];
        for (int k = 0; k < i; ++k) v -= l[i][k] * y[k];
        y[i] = v * inv_diag[i];
      }
      double x[4];
      back3(y, y[3] * inv_diag[3], x);
      // Keep the scale bounded (each step grows it by up to 1 / mu).
      const double n = std::max({std::abs(x[0]), std::abs(x[1]), std::abs(x[2]), std::abs(x[3])});
      if (!(n > 0) || !std::isfinite(n)) break;
      const double inv = 1.0 / n;
      for (int i = 0; i < 4; ++i) X[i] = x[i] * inv;
    }
  }
  const double norm = std::sqrt(X[0] * X[0] + X[1] * X[1] + X[2] * X[2] + X[3] * X[3]);
  if (!(std::abs(X[3]) > 1e-12 * norm)) return false;
  const Eigen::Vector3d p(X[0] / X[3], X[1] / X[3], X[2] / X[3]);
  if (!AllFinite(p)) return false;
  *point3D = p;
  return true;
}

}  // namespace

bool TriangulateDlt(const std::vector<Eigen::Matrix3x4d>& cams_from_world,
                    const std::vector<Eigen::Vector2d>& points, Eigen::Vector3d* point3D_in_world) {
  const size_t n = cams_from_world.size();
  if (n < 2 || points.size() != n) return false;
  // Upper triangle of A^T A with unit-length rows x P3 - P1, y P3 - P2.
  double S[4][4] = {};
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Matrix3x4d& P = cams_from_world[i];
    for (int k = 0; k < 2; ++k) {
      double r[4];
      const double u = points[i](k);
      for (int c = 0; c < 4; ++c) r[c] = u * P(2, c) - P(k, c);
      const double n2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3];
      if (!(n2 > 0)) return false;
      const double inv = 1.0 / n2;
      for (int a = 0; a < 4; ++a) {
        const double ra = r[a] * inv;
        for (int b = a; b < 4; ++b) S[a][b] += ra * r[b];
      }
    }
  }
  return PointFromNormalMatrix(S, point3D_in_world);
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
