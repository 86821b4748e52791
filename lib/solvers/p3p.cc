// P3P (Lambda Twist) and the fourth-point disambiguation (lib/solvers/pose.h).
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


namespace {

// The largest of the three cross products of the rows of a rank-2
// symmetric matrix: a (non-normalized) null vector. Scalar code (Eigen's
// cross products and norms here were a tenth of P3P).
inline Eigen::Vector3d NullOfRank2(const Eigen::Matrix3d& A) {
  const double a = A(0, 0), b = A(0, 1), c = A(0, 2), d = A(1, 1), e = A(1, 2), f = A(2, 2);
  // rows r0 = (a b c), r1 = (b d e), r2 = (c e f).
  const Eigen::Vector3d c01(b * e - c * d, c * b - a * e, a * d - b * b);
  const Eigen::Vector3d c02(b * f - c * e, c * c - a * f, a * e - b * c);
  const Eigen::Vector3d c12(d * f - e * e, e * c - b * f, b * e - d * c);
  const double n01 = c01.squaredNorm(), n02 = c02.squaredNorm(), n12 = c12.squaredNorm();
  if (n01 >= n02 && n01 >= n12) return c01;
  return n02 >= n12 ? c02 : c12;
}

// Gauss-Newton on the three P3P distance equations. The Jacobian is solved
// by its adjugate (Eigen's general 3x3 inverse was the costliest step).
inline void RefineLambdas(const double a12, const double a13, const double a23, const double b12,
                          const double b13, const double b23, Eigen::Vector3d* lambda) {
  double l0 = (*lambda)(0), l1 = (*lambda)(1), l2 = (*lambda)(2);
  const double tol = 1e-15 * (a12 + a13 + a23);
  for (int it = 0; it < 5; ++it) {
    const double r0 = l0 * l0 + l1 * l1 - 2 * b12 * l0 * l1 - a12;
    const double r1 = l0 * l0 + l2 * l2 - 2 * b13 * l0 * l2 - a13;
    const double r2 = l1 * l1 + l2 * l2 - 2 * b23 * l1 * l2 - a23;
    if (std::max({std::abs(r0), std::abs(r1), std::abs(r2)}) < tol) break;
    // J = [[j00 j01 0], [j10 0 j12], [0 j21 j22]].
    const double j00 = 2 * (l0 - b12 * l1), j01 = 2 * (l1 - b12 * l0);
    const double j10 = 2 * (l0 - b13 * l2), j12 = 2 * (l2 - b13 * l0);
    const double j21 = 2 * (l1 - b23 * l2), j22 = 2 * (l2 - b23 * l1);
    const double det = -j00 * j12 * j21 - j01 * j10 * j22;
    if (!(std::abs(det) > 0)) break;
    const double inv = 1.0 / det;
    // J^-1 = adj(J) / det.
    const double s0 = (-j12 * j21 * r0 - j01 * j22 * r1 + j01 * j12 * r2) * inv;
    const double s1 = (-j10 * j22 * r0 + j00 * j22 * r1 - j00 * j12 * r2) * inv;
    const double s2 = (j10 * j21 * r0 - j00 * j21 * r1 - j01 * j10 * r2) * inv;
    if (!std::isfinite(s0 + s1 + s2)) break;
    l0 -= s0;
    l1 -= s1;
    l2 -= s2;
  }
  *lambda = Eigen::Vector3d(l0, l1, l2);
}

// Real roots of the monic cubic x^3 + a x^2 + b x + c without cbrt, acos or
// cos (libm's cbrt was the costliest step of P3P). One outer root by Newton
// from Persson & Nordberg's start (the root of the second-order expansion at
// the stationary point on the root's side, or the inflection point when the
// cubic is monotone); with three real roots (local maximum >= 0 >= local
// minimum) the other two come from the deflated quadratic, Newton-polished
// on the cubic. Returns the number written to roots.
inline int SolveMonicCubicNewton(const double a, const double b, const double c,
                                 double roots[3]) {
  const auto f = [&](double x) { return ((x + a) * x + b) * x + c; };
  const auto newton = [&](double x, int max_it) {
    for (int it = 0; it < max_it; ++it) {
      const double fx = f(x);
      const double df = (3 * x + 2 * a) * x + b;
      if (!(df != 0)) break;
      const double dx = fx / df;
      x -= dx;
      // Quadratic convergence: after a step of 1e-9 |x| the error is ~1e-18 |x|.
      if (!(std::abs(dx) > 1e-9 * std::abs(x))) break;
    }
    return x;
  };
  const double d = a * a - 3 * b;  // stationary points at (-a +- sqrt(d)) / 3
  if (d > 0) {
    const double v = std::sqrt(d);
    const double t1 = (-a - v) / 3;  // local maximum; f'' = -2v there
    const double k1 = f(t1);
    if (k1 > 0) {
      // A root left of t1: the leftmost.
      roots[0] = newton(t1 - std::sqrt(k1 / v), 20);
      const double t2 = (-a + v) / 3;  // local minimum
      if (!(f(t2) < 0)) return 1;
      // Deflate: x^3 + a x^2 + b x + c = (x - r)(x^2 + p1 x + p0).
      const double r = roots[0];
      const double p1 = a + r, p0 = b + p1 * r;
      const double disc = p1 * p1 - 4 * p0;
      if (!(disc >= 0)) return 1;
      const double q = -0.5 * (p1 + std::copysign(std::sqrt(disc), p1));
      if (!(q != 0)) return 1;
      roots[1] = newton(p0 / q, 3);
      roots[2] = newton(q, 3);
      return 3;
    }
    const double t2 = (-a + v) / 3;  // the only root is right of the local minimum
    roots[0] = newton(t2 + std::sqrt(std::max(-f(t2), 0.0) / v), 20);
    return 1;
  }
  roots[0] = newton(-a / 3, 20);
  return 1;
}

}  // namespace

int P3P(const std::array<Eigen::Vector3d, 3>& rays_in_cam,
        const std::array<Eigen::Vector3d, 3>& points3D_in_world,
        std::vector<Rigid3d>* cams_from_world) {
  cams_from_world->clear();
  const Eigen::Vector3d y1 = rays_in_cam[0].normalized(), y2 = rays_in_cam[1].normalized(),
                        y3 = rays_in_cam[2].normalized();
  const Eigen::Vector3d& x1 = points3D_in_world[0];
  const Eigen::Vector3d& x2 = points3D_in_world[1];
  const Eigen::Vector3d& x3 = points3D_in_world[2];
  const Eigen::Vector3d d12 = x1 - x2, d13 = x1 - x3;
  const double a12 = d12.squaredNorm(), a13 = d13.squaredNorm(), a23 = (x2 - x3).squaredNorm();
  const double b12 = y1.dot(y2), b13 = y1.dot(y3), b23 = y2.dot(y3);
  // Degenerate: non-finite, repeated or collinear points, parallel rays.
  const Eigen::Vector3d normal_w = d12.cross(d13);
  if (!std::isfinite(a12 + a13 + a23 + b12 + b13 + b23) ||
      !(normal_w.squaredNorm() > 1e-20 * a12 * a13) || !(std::abs(b12) < 1 - 1e-14) ||
      !(std::abs(b13) < 1 - 1e-14) || !(std::abs(b23) < 1 - 1e-14)) {
    return 0;
  }

  // Lambda^T D Lambda = 0 for D1 = a23 M12 - a12 M23 and D2 = a23 M13 - a13 M23.
  Eigen::Matrix3d D1, D2;
  D1 << a23, -a23 * b12, 0, -a23 * b12, a23 - a12, a12 * b23, 0, a12 * b23, -a12;
  D2 << a23, 0, -a23 * b13, 0, -a13, a13 * b23, -a23 * b13, a13 * b23, a23 - a13;
  // det(D1 + g D2) = c3 g^3 + c2 g^2 + c1 g + c0, by exact interpolation.
  // Determinants of symmetric 3x3 matrices from their upper triangles.
  const auto sym_det = [](const Eigen::Matrix3d& M) {
    const double p = M(0, 0), q = M(0, 1), r = M(0, 2), s = M(1, 1), t = M(1, 2), u = M(2, 2);
    return p * (s * u - t * t) - q * (q * u - r * t) + r * (q * t - s * r);
  };
  const double c0 = sym_det(D1), c3 = sym_det(D2);
  const double dp = sym_det(D1 + D2), dm = sym_det(D1 - D2);
  const double c2 = 0.5 * (dp + dm) - c0, c1 = 0.5 * (dp - dm) - c3;
  double gammas[3];
  const double cubic_scale = std::max({std::abs(c3), std::abs(c2), std::abs(c1), std::abs(c0)});
  const int num_gammas =
      std::abs(c3) > 1e-14 * cubic_scale
          ? SolveMonicCubicNewton(c2 / c3, c1 / c3, c0 / c3, gammas)
          : solvers_internal::SolveCubicReal(c3, c2, c1, c0, gammas);
  // Any real root makes D0 = D1 + g D2 degenerate; use the one for which D0
  // is most clearly indefinite (a pair of real planes).
  int best_g = -1;
  double best_score = 0;
  for (int i = 0; i < num_gammas; ++i) {
    const Eigen::Matrix3d D0 = D1 + gammas[i] * D2;
    const double tr = D0.trace();
    const double pm = D0(0, 0) * D0(1, 1) - D0(0, 1) * D0(0, 1) + D0(0, 0) * D0(2, 2) -
                      D0(0, 2) * D0(0, 2) + D0(1, 1) * D0(2, 2) - D0(1, 2) * D0(1, 2);
    const double score = pm / (tr * tr - 2 * pm);  // sigma1 sigma2 / (sigma1^2 + sigma2^2)
    if (score < best_score) {
      best_score = score;
      best_g = i;
    }
  }
  if (best_g < 0) return 0;
  const Eigen::Matrix3d D0 = D1 + gammas[best_g] * D2;
  // Eigen-decomposition of D0 with the known eigenvalue 0.
  const double tr = D0.trace();
  const double pm = D0(0, 0) * D0(1, 1) - D0(0, 1) * D0(0, 1) + D0(0, 0) * D0(2, 2) -
                    D0(0, 2) * D0(0, 2) + D0(1, 1) * D0(2, 2) - D0(1, 2) * D0(1, 2);
  const double disc = std::sqrt(std::max(tr * tr - 4 * pm, 0.0));
  const double sigma1 = 0.5 * (tr + (tr >= 0 ? disc : -disc));
  const double sigma2 = pm / sigma1;
  const Eigen::Vector3d e3 = NullOfRank2(D0).normalized();
  const Eigen::Vector3d e1 = NullOfRank2(D0 - sigma1 * Eigen::Matrix3d::Identity()).normalized();
  const Eigen::Vector3d e2 = e3.cross(e1);
  const double s = std::sqrt(-sigma2 / sigma1);

  // World triangle frame X = [d12 d13 n], n = d12 x d13, inverted once:
  // the rows of X^-1 are (d13 x n, n x d12, n) / |n|^2.
  Eigen::Matrix3d X_inv;
  X_inv.row(0) = d13.cross(normal_w);
  X_inv.row(1) = normal_w.cross(d12);
  X_inv.row(2) = normal_w;
  X_inv *= 1.0 / normal_w.squaredNorm();

  for (int sign = -1; sign <= 1; sign += 2) {
    // Lambda lies on the plane p^T Lambda = 0, i.e. lambda1 = w0 lambda2 + w1 lambda3.
    const Eigen::Vector3d p = e1 + sign * s * e2;
    if (!(std::abs(p(0)) > 1e-12 * p.norm())) continue;
    const double w0 = -p(1) / p(0), w1 = -p(2) / p(0);
    // With tau = lambda2 / lambda3, the (1,2) and (2,3) equations give
    // A tau^2 + B tau + C = 0.
    const double A = a23 * (w0 * w0 + 1 - 2 * b12 * w0) - a12;
    const double B = 2 * a23 * w1 * (w0 - b12) + 2 * a12 * b23;
    const double C = a23 * w1 * w1 - a12;
    double taus[2];
    int num_taus = 0;
    const double quad_scale = std::max({std::abs(A), std::abs(B), std::abs(C)});
    if (std::abs(A) < 1e-14 * quad_scale) {
      if (std::abs(B) >= 1e-14 * quad_scale) taus[num_taus++] = -C / B;
    } else {
      const double disc = B * B - 4 * A * C;
      if (!(disc >= 0)) continue;
      const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
      if (q != 0) taus[num_taus++] = C / q;
      taus[num_taus++] = q / A;
    }
    for (int i = 0; i < num_taus; ++i) {
      const double tau = taus[i];
      if (!(tau > 0)) continue;
      const double q = tau * tau - 2 * b23 * tau + 1;
      const double l3 = std::sqrt(a23 / q);
      const double l2 = tau * l3;
      const double l1 = w0 * l2 + w1 * l3;
      if (!(l1 > 0)) continue;
      Eigen::Vector3d lambda(l1, l2, l3);
      RefineLambdas(a12, a13, a23, b12, b13, b23, &lambda);
      if (!(lambda.minCoeff() > 0)) continue;
      // Reject spurious roots: all three equations must hold.
      const double r12 = lambda(0) * lambda(0) + lambda(1) * lambda(1) - 2 * b12 * lambda(0) * lambda(1) - a12;
      const double r13 = lambda(0) * lambda(0) + lambda(2) * lambda(2) - 2 * b13 * lambda(0) * lambda(2) - a13;
      const double r23 = lambda(1) * lambda(1) + lambda(2) * lambda(2) - 2 * b23 * lambda(1) * lambda(2) - a23;
      if (std::abs(r12) + std::abs(r13) + std::abs(r23) > 1e-8 * (a12 + a13 + a23)) continue;
      const Eigen::Vector3d z1 = lambda(0) * y1, z2 = lambda(1) * y2, z3 = lambda(2) * y3;
      Eigen::Matrix3d Y;
      Y << z1 - z2, z1 - z3, (z1 - z2).cross(z1 - z3);
      const Eigen::Matrix3d R = Y * X_inv;
      const Eigen::Quaterniond q_rot = Eigen::Quaterniond(R).normalized();
      const Eigen::Vector3d t = z1 - R * x1;
      if (!AllFinite(t) || !std::isfinite(q_rot.w())) continue;
      // The two planes can produce the same root: keep distinct solutions.
      bool duplicate = false;
      for (const Rigid3d& other : *cams_from_world) {
        if ((other.translation - t).norm() < 1e-9 * (1 + t.norm()) &&
            std::abs(other.rotation.dot(q_rot)) > 1 - 1e-12) {
          duplicate = true;
        }
      }
      if (!duplicate) cams_from_world->emplace_back(q_rot, t);
    }
  }
  return static_cast<int>(cams_from_world->size());
}

int SelectPoseByFourthPoint(const std::vector<Rigid3d>& cams_from_world,
                            const Eigen::Vector3d& ray4_in_cam,
                            const Eigen::Vector3d& point4_in_world, double* angle_deg) {
  int best = -1;
  double best_angle = 0;
  for (size_t i = 0; i < cams_from_world.size(); ++i) {
    const Eigen::Vector3d predicted = cams_from_world[i] * point4_in_world;
    if (!AllFinite(predicted)) continue;
    const double angle = AngleBetweenDeg(predicted, ray4_in_cam);
    if (best < 0 || angle < best_angle) {
      best = static_cast<int>(i);
      best_angle = angle;
    }
  }
  if (angle_deg && best >= 0) *angle_deg = best_angle;
  return best;
}

}  // namespace mvg
