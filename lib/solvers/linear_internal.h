// Internal helpers of lib/solvers (not a public API): null spaces of small
// linear systems, Hartley normalization, tangent bases of rays, polynomial
// roots. Header-only so that fixed sizes inline into each solver.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace mvg::solvers_internal {

// Relative singular-value threshold below which a system is called rank
// deficient. Exact degenerate configurations give ~1e-15 after
// normalization; near-degenerate but usable noisy ones are far above.
constexpr double kRankTolerance = 1e-10;

template <typename Derived>
inline bool AllFinite(const Eigen::MatrixBase<Derived>& m) {
  return ((m - m).array() == (m - m).array()).all();
}

// T with T [p; 1] centred at the origin and mean distance sqrt(2).
// Returns false for non-finite points or all points (nearly) equal.
inline bool HartleyNormalization(const std::vector<Eigen::Vector2d>& points, Eigen::Matrix3d* T) {
  const int n = static_cast<int>(points.size());
  if (n == 0) return false;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= n;
  double mean_dist = 0;
  for (const auto& p : points) mean_dist += (p - centroid).norm();
  mean_dist /= n;
  if (!std::isfinite(mean_dist) || !(mean_dist > 1e-12 * (1.0 + centroid.norm()))) return false;
  const double s = std::sqrt(2.0) / mean_dist;
  *T << s, 0, -s * centroid.x(), 0, s, -s * centroid.y(), 0, 0, 1;
  return true;
}

// Accumulates rows of an over-determined homogeneous system A x = 0 into
// the upper-triangular factor R of A = Q R by Givens rotations, without
// allocating; the least-squares null vector is then that of R.
template <int Cols>
class RowQR {
 public:
  using Row = Eigen::Matrix<double, 1, Cols>;
  RowQR() { R_.setZero(); }
  void AddRow(Row row) {
    for (int i = 0; i < Cols; ++i) {
      const double b = row(i);
      if (b == 0) continue;
      const double a = R_(i, i);
      const double r = std::hypot(a, b);
      const double c = a / r, s = b / r;
      for (int j = i; j < Cols; ++j) {
        const double rij = R_(i, j), xj = row(j);
        R_(i, j) = c * rij + s * xj;
        row(j) = -s * rij + c * xj;
      }
    }
    ++num_rows_;
  }
  // The right singular vector of the smallest singular value. Returns false
  // if the null space has dimension > 1 (second-smallest singular value
  // below kRankTolerance relative to the largest) or values are not finite.
  bool NullVector(Eigen::Matrix<double, Cols, 1>* x, int null_dim = 1) const {
    if (!AllFinite(R_)) return false;
    Eigen::JacobiSVD<Eigen::Matrix<double, Cols, Cols>> svd(R_, Eigen::ComputeFullV);
    const auto& s = svd.singularValues();
    if (!(s(0) > 0) || s(Cols - 1 - null_dim) < kRankTolerance * s(0)) return false;
    *x = svd.matrixV().col(Cols - 1);
    return true;
  }
  const Eigen::Matrix<double, Cols, Cols>& R() const { return R_; }
  int num_rows() const { return num_rows_; }

 private:
  Eigen::Matrix<double, Cols, Cols> R_;
  int num_rows_ = 0;
};

// For a system with fewer rows than columns given as its transpose At
// (Cols x Rows, one equation per column), an orthonormal basis of the null
// space (Cols x (Cols - Rows)): Householder QR of At, then the trailing
// columns of Q = H_0 ... H_{Rows-1} applied to unit vectors. Hand-written on
// fixed arrays (Eigen's Householder paths are generic-size and several times
// slower at 9 x 8). Returns false if a diagonal entry of R falls below
// kRankTolerance relative to the largest (rank deficiency), or non-finite.
template <int Cols, int Rows>
inline bool NullSpaceOfTransposed(const Eigen::Matrix<double, Cols, Rows>& At,
                                  Eigen::Matrix<double, Cols, Cols - Rows>* basis) {
  static_assert(Rows < Cols, "needs fewer equations than unknowns");
  if (!AllFinite(At)) return false;
  double a[Rows][Cols];  // a[j] is column j of At
  for (int j = 0; j < Rows; ++j) {
    for (int i = 0; i < Cols; ++i) a[j][i] = At(i, j);
  }
  double beta[Rows];
  double rmax = 0, rmin = std::numeric_limits<double>::infinity();
  for (int j = 0; j < Rows; ++j) {
    double norm2 = 0;
    for (int i = j; i < Cols; ++i) norm2 += a[j][i] * a[j][i];
    const double norm = std::sqrt(norm2);
    const double alpha = a[j][j] > 0 ? -norm : norm;
    rmax = std::max(rmax, norm);
    rmin = std::min(rmin, norm);
    if (!(norm > 0)) return false;
    // v = x - alpha e_j stored in place of x; H = I - beta v v^T.
    a[j][j] -= alpha;
    const double vv = norm2 - 2 * alpha * (a[j][j] + alpha) + alpha * alpha;
    beta[j] = 2.0 / vv;
    for (int k = j + 1; k < Rows; ++k) {
      double dot = 0;
      for (int i = j; i < Cols; ++i) dot += a[j][i] * a[k][i];
      dot *= beta[j];
      for (int i = j; i < Cols; ++i) a[k][i] -= dot * a[j][i];
    }
  }
  if (!(rmin > kRankTolerance * rmax)) return false;
  for (int c = 0; c < Cols - Rows; ++c) {
    double q[Cols] = {};
    q[Rows + c] = 1.0;
    for (int j = Rows - 1; j >= 0; --j) {
      double dot = 0;
      for (int i = j; i < Cols; ++i) dot += a[j][i] * q[i];
      dot *= beta[j];
      for (int i = j; i < Cols; ++i) q[i] -= dot * a[j][i];
    }
    for (int i = 0; i < Cols; ++i) (*basis)(i, c) = q[i];
  }
  return true;
}

// An orthonormal pair (b1, b2) spanning the plane orthogonal to ray.
inline void TangentBasis(const Eigen::Vector3d& ray, Eigen::Vector3d* b1, Eigen::Vector3d* b2) {
  const Eigen::Vector3d d = ray.normalized();
  // Cross with the axis least aligned with d for a well-conditioned result.
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  int k = 0;
  d.cwiseAbs().minCoeff(&k);
  axis(k) = 1;
  *b1 = d.cross(axis).normalized();
  *b2 = d.cross(*b1);
}

// Real roots of c3 x^3 + c2 x^2 + c1 x + c0 (degrades to quadratic/linear
// when leading coefficients vanish). Roots are Newton-polished. Returns the
// number written to roots.
inline int SolveCubicReal(double c3, double c2, double c1, double c0, double roots[3]) {
  const double scale = std::max({std::abs(c3), std::abs(c2), std::abs(c1), std::abs(c0)});
  if (!(scale > 0) || !std::isfinite(scale)) return 0;
  if (std::abs(c3) < 1e-14 * scale) {
    if (std::abs(c2) < 1e-14 * scale) {
      if (std::abs(c1) < 1e-14 * scale) return 0;
      roots[0] = -c0 / c1;
      return 1;
    }
    const double disc = c1 * c1 - 4 * c2 * c0;
    if (disc < 0) return 0;
    const double q = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
    int n = 0;
    if (q != 0) roots[n++] = c0 / q;
    roots[n++] = q / c2;
    return n;
  }
  const double a = c2 / c3, b = c1 / c3, c = c0 / c3;
  // Depressed cubic t^3 + p t + q with x = t - a/3.
  const double a3 = a / 3.0;
  const double p = b - a * a3;
  const double q = 2.0 * a3 * a3 * a3 - a3 * b + c;
  int n = 0;
  const double disc = q * q / 4.0 + p * p * p / 27.0;
  if (disc > 0) {
    const double sq = std::sqrt(disc);
    const double u = std::cbrt(-q / 2.0 + (q > 0 ? -sq : sq));
    const double t = (u != 0) ? u - p / (3.0 * u) : 0.0;
    roots[n++] = t - a3;
  } else {
    const double m = 2.0 * std::sqrt(std::max(-p / 3.0, 0.0));
    const double arg = (m != 0) ? std::clamp(3.0 * q / (p * m), -1.0, 1.0) : 0.0;
    const double theta = std::acos(arg) / 3.0;
    for (int k = 0; k < 3; ++k) roots[n++] = m * std::cos(theta - 2.0 * M_PI * k / 3.0) - a3;
  }
  for (int i = 0; i < n; ++i) {
    double x = roots[i];
    for (int it = 0; it < 3; ++it) {
      const double f = ((x + a) * x + b) * x + c;
      const double df = (3 * x + 2 * a) * x + b;
      if (df == 0) break;
      const double dx = f / df;
      x -= dx;
      if (std::abs(dx) <= 1e-16 * std::abs(x)) break;
    }
    roots[i] = x;
  }
  return n;
}

}  // namespace mvg::solvers_internal
