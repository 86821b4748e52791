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

namespace {

// The rotation nearest to S in the Frobenius norm (orthogonal Procrustes:
// U V^T for S = U Sigma V^T when det(S) > 0), as the polar factor of S by
// Higham's Newton iteration X <- (g X + X^-T / g) / 2 with Frobenius-norm
// scaling g while far from orthogonal (Higham, "Computing the polar
// decomposition", SIAM J. Sci. Stat. Comput. 1986); a 3x3 JacobiSVD here was
// a tenth of EPnP. Falls back to the SVD (with the reflection fix) when
// det(S) <= 0 or S is nearly singular (coplanar points), where the polar
// factor is not the answer or is ill-determined, and if it fails to converge.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& S) {
  const double norm = S.norm();
  if (!(norm > 0) || !std::isfinite(norm)) return ProjectToRotation(S);
  const double inv_norm = 1.0 / norm;
  double x[3][3];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) x[r][c] = S(r, c) * inv_norm;
  }
  bool scaled = true;
  for (int it = 0; it < 30; ++it) {
    // Cofactors: X^-T = cof(X) / det(X).
    const double c00 = x[1][1] * x[2][2] - x[1][2] * x[2][1];
    const double c01 = x[1][2] * x[2][0] - x[1][0] * x[2][2];
    const double c02 = x[1][0] * x[2][1] - x[1][1] * x[2][0];
    const double c10 = x[0][2] * x[2][1] - x[0][1] * x[2][2];
    const double c11 = x[0][0] * x[2][2] - x[0][2] * x[2][0];
    const double c12 = x[0][1] * x[2][0] - x[0][0] * x[2][1];
    const double c20 = x[0][1] * x[1][2] - x[0][2] * x[1][1];
    const double c21 = x[0][2] * x[1][0] - x[0][0] * x[1][2];
    const double c22 = x[0][0] * x[1][1] - x[0][1] * x[1][0];
    const double det = x[0][0] * c00 + x[0][1] * c01 + x[0][2] * c02;
    double nx2 = 0;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) nx2 += x[r][c] * x[r][c];
    }
    // det / |X|^3 is at most 3^-1.5 (orthogonal X); below 1e-6 the singular
    // values are spread by 1e6 or more.
    if (!(det > 1e-6 * nx2 * std::sqrt(nx2))) break;
    const double cof[3][3] = {{c00, c01, c02}, {c10, c11, c12}, {c20, c21, c22}};
    double g = 1;
    if (scaled) {
      double nc2 = 0;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) nc2 += cof[r][c] * cof[r][c];
      }
      // g = sqrt(|X^-1| / |X|).
      g = std::sqrt(std::sqrt(nc2 / nx2) / det);
    }
    const double a = 0.5 * g, b = 0.5 / (g * det);
    double delta2 = 0;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        const double next = a * x[r][c] + b * cof[r][c];
        const double dx = next - x[r][c];
        delta2 += dx * dx;
        x[r][c] = next;
      }
    }
    if (!(delta2 < 1e300)) break;
    // Quadratic convergence: after a step of 1e-8 the error is ~1e-16.
    if (delta2 < 1e-16) {
      Eigen::Matrix3d R;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) R(r, c) = x[r][c];
      }
      return R;
    }
    // Scaling only pays far from convergence (and would slow the final steps).
    if (delta2 < 1e-4) scaled = false;
  }
  return ProjectToRotation(S);
}

// Kabsch: the rigid (R, t) minimizing sum |points_in_cam - (R X + t)|^2.
bool RigidFromPoints(const std::vector<Eigen::Vector3d>& points_in_world,
                     const Eigen::Vector3d* points_in_cam, Rigid3d* cam_from_world) {
  const size_t n = points_in_world.size();
  Eigen::Vector3d cw = Eigen::Vector3d::Zero(), cc = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    cw += points_in_world[i];
    cc += points_in_cam[i];
  }
  cw /= n;
  cc /= n;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) S += (points_in_cam[i] - cc) * (points_in_world[i] - cw).transpose();
  if (!AllFinite(S)) return false;
  const Eigen::Matrix3d R = NearestRotation(S);
  *cam_from_world = Rigid3d(Eigen::Quaterniond(R).normalized(), cc - R * cw);
  return cam_from_world->AllFinite();
}

// Tangent-plane residuals (b1.p, b2.p) / (d.p), about the angular error, and
// their Gauss-Newton refinement over (rotation increment, translation).
struct RayResiduals {
  // Per-thread buffers reused across calls: no heap allocation once warm
  // (EPnP is called in RANSAC inner loops).
  std::vector<Eigen::Vector3d>& d;
  std::vector<Eigen::Vector3d>& b1;
  std::vector<Eigen::Vector3d>& b2;
  static std::vector<Eigen::Vector3d>& Buffer(int k) {
    thread_local std::vector<Eigen::Vector3d> buffers[3];
    return buffers[k];
  }
  explicit RayResiduals(const std::vector<Eigen::Vector3d>& rays) : d(Buffer(0)), b1(Buffer(1)), b2(Buffer(2)) {
    d.resize(rays.size());
    b1.resize(rays.size());
    b2.resize(rays.size());
    for (size_t i = 0; i < rays.size(); ++i) {
      d[i] = rays[i].normalized();
      solvers_internal::TangentBasis(d[i], &b1[i], &b2[i]);
    }
  }
  double Cost(const std::vector<Eigen::Vector3d>& X, const Rigid3d& cam_from_world) const {
    double cost = 0;
    for (size_t i = 0; i < X.size(); ++i) {
      const Eigen::Vector3d p = cam_from_world * X[i];
      const double z = d[i].dot(p);
      // Behind the camera: the maximal tangent error plus the depth deficit.
      if (!(z > 0)) {
        cost += 1e6 + p.squaredNorm();
        continue;
      }
      const double e1 = b1[i].dot(p) / z, e2 = b2[i].dot(p) / z;
      cost += e1 * e1 + e2 * e2;
    }
    return cost;
  }
  void Refine(const std::vector<Eigen::Vector3d>& X, Rigid3d* cam_from_world, int iterations) const {
    double cost = Cost(X, *cam_from_world);
    // Already an exact fit (RMS tangent error below 1e-12 rad, as on
    // noise-free data): a Gauss-Newton step cannot improve it, and building
    // the normal equations was a fifth of EPnP.
    if (cost < 1e-24 * X.size()) return;
    for (int it = 0; it < iterations; ++it) {
      Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> Jtr = Eigen::Matrix<double, 6, 1>::Zero();
      for (size_t i = 0; i < X.size(); ++i) {
        const Eigen::Vector3d RX = cam_from_world->rotation * X[i];
        const Eigen::Vector3d p = RX + cam_from_world->translation;
        const double z = d[i].dot(p);
        if (!(z > 0)) continue;
        const double u1 = b1[i].dot(p), u2 = b2[i].dot(p);
        // d r / d p for r = u / z.
        const Eigen::Vector3d g1 = (b1[i] - (u1 / z) * d[i]) / z;
        const Eigen::Vector3d g2 = (b2[i] - (u2 / z) * d[i]) / z;
        // p(omega, delta) = exp(omega) R X + t + delta: dp = -[RX]_x omega + delta.
        Eigen::Matrix<double, 1, 6> J1, J2;
        J1 << RX.cross(g1).transpose(), g1.transpose();
        J2 << RX.cross(g2).transpose(), g2.transpose();
        JtJ += J1.transpose() * J1 + J2.transpose() * J2;
        Jtr += J1.transpose() * (u1 / z) + J2.transpose() * (u2 / z);
      }
      const Eigen::Matrix<double, 6, 1> step = JtJ.ldlt().solve(-Jtr);
      if (!AllFinite(step)) return;
      Rigid3d candidate(
          (Eigen::Quaterniond(RotationFromAngleAxis(step.head<3>())) * cam_from_world->rotation)
              .normalized(),
          cam_from_world->translation + step.tail<3>());
      const double new_cost = Cost(X, candidate);
      if (!(new_cost < cost)) return;
      const bool converged = cost - new_cost < 1e-15 * (cost + 1e-300) || new_cost < 1e-30;
      *cam_from_world = candidate;
      cost = new_cost;
      if (converged) return;
    }
  }
};

// EPnP with K control points (4 general, 3 planar): unknowns are the 3K
// camera-frame control-point coordinates.
template <int K>
bool EPnPWithControlPoints(const std::vector<Eigen::Vector3d>& rays,
                           const std::vector<Eigen::Vector3d>& X, const Eigen::Vector3d& centroid,
                           const Eigen::Matrix3d& axes, const Eigen::Vector3d& extents,
                           const RayResiduals& residuals, Rigid3d* cam_from_world) {
  constexpr int kU = 3 * K;
  constexpr int kPairs = K * (K - 1) / 2;
  const size_t n = X.size();
  // World control points: centroid and centroid + extent * axis.
  Eigen::Vector3d cw[K];
  cw[0] = centroid;
  for (int j = 1; j < K; ++j) cw[j] = centroid + extents(j - 1) * axes.col(j - 1);
  // Barycentric coordinates and the normal matrix M^T M.
  thread_local std::vector<Eigen::Matrix<double, K, 1>> alphas;
  alphas.resize(n);
  Eigen::Matrix<double, kU, kU> MtM;
  double mtm_upper[kU][kU] = {};
  double aat[K][K] = {};
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d dX = X[i] - centroid;
    Eigen::Matrix<double, K, 1> a;
    double sum = 0;
    for (int j = 1; j < K; ++j) {
      a(j) = axes.col(j - 1).dot(dX) / extents(j - 1);
      sum += a(j);
    }
    a(0) = 1 - sum;
    alphas[i] = a;
    // The two rows of point i are alpha^T (x) b1^T and alpha^T (x) b2^T, so
    // their contribution is (alpha alpha^T) (x) (b1 b1^T + b2 b2^T) =
    // (alpha alpha^T) (x) I - w w^T with w = alpha (x) d: a K x K sum for
    // the identity part (added to the diagonal blocks below) and a rank-1
    // update on contiguous rows (upper triangle only; mirrored below).
    const Eigen::Vector3d& d = residuals.d[i];
    double w[kU];
    for (int j = 0; j < K; ++j) {
      for (int u = 0; u < 3; ++u) w[3 * j + u] = a(j) * d(u);
    }
    for (int j = 0; j < K; ++j) {
      for (int k = j; k < K; ++k) aat[j][k] += a(j) * a(k);
    }
    for (int r = 0; r < kU; ++r) {
      const double wr = w[r];
      for (int c = r; c < kU; ++c) mtm_upper[r][c] -= wr * w[c];
    }
  }
  for (int r = 0; r < kU; ++r) {
    for (int c = r; c < kU; ++c) MtM(r, c) = mtm_upper[r][c];
  }
  for (int j = 0; j < K; ++j) {
    for (int k = j; k < K; ++k) {
      for (int u = 0; u < 3; ++u) MtM(3 * j + u, 3 * k + u) += aat[j][k];
    }
  }
  for (int u = 0; u < kU; ++u) {
    for (int v = 0; v < u; ++v) MtM(u, v) = MtM(v, u);
  }
  constexpr int kMaxN = K == 4 ? 4 : 3;
  // Null-space vectors v_1..v_N, smallest eigenvalues first. A full 12 x 12
  // eigen-decomposition was 60% of the solver; only the kMaxN smallest
  // eigenvectors are needed, so: subspace (block inverse) iteration with a
  // tiny shift, which converges at (l_k + mu) / (l_{kMaxN+1} + mu) per step,
  // at once for the exact-data kernel.
  // Inaccuracy in the higher vectors only affects the initial betas, which
  // are refined below, and the pose is refined at the end.
  if (!AllFinite(MtM)) return false;
  const double shift = 1e-12 * MtM.trace();
  // Cholesky L L^T of MtM + shift I, hand-written (Eigen's solve with a
  // matrix right-hand side takes its blocked GEMM/TRSM paths at this size).
  double chol[kU][kU], inv_diag[kU];
  for (int c = 0; c < kU; ++c) {
    double d = MtM(c, c) + shift;
    for (int k = 0; k < c; ++k) d -= chol[c][k] * chol[c][k];
    if (!(d > 0)) return false;
    chol[c][c] = std::sqrt(d);
    const double inv = 1.0 / chol[c][c];
    inv_diag[c] = inv;
    for (int r = c + 1; r < kU; ++r) {
      double v = MtM(r, c);
      for (int k = 0; k < c; ++k) v -= chol[r][k] * chol[c][k];
      chol[r][c] = v * inv;
    }
  }
  static const Eigen::Matrix<double, kU, kMaxN> kStart = [] {
    Eigen::Matrix<double, kU, kMaxN> start;
    for (int r = 0; r < kU; ++r) {
      for (int k = 0; k < kMaxN; ++k) start(r, k) = std::cos(1.0 + 0.7 * r + 2.3 * k * r + k);  // fixed, generic
    }
    return start;
  }();
  Eigen::Matrix<double, kU, kMaxN> V = kStart;
  for (int it = 0; it < 3; ++it) {
    // L L^T X = V for all kMaxN columns at once (rows of kMaxN contiguous
    // values: each factor entry is loaded once per row and the column loop
    // vectorizes; one column at a time was a quarter of EPnP).
    double Y[kU][kMaxN];
    for (int r = 0; r < kU; ++r) {
      double v[kMaxN];
      for (int k = 0; k < kMaxN; ++k) v[k] = V(r, k);
      for (int q = 0; q < r; ++q) {
        const double l = chol[r][q];
        for (int k = 0; k < kMaxN; ++k) v[k] -= l * Y[q][k];
      }
      for (int k = 0; k < kMaxN; ++k) Y[r][k] = v[k] * inv_diag[r];
    }
    double Xs[kU][kMaxN];
    for (int r = kU - 1; r >= 0; --r) {
      double v[kMaxN];
      for (int k = 0; k < kMaxN; ++k) v[k] = Y[r][k];
      for (int q = r + 1; q < kU; ++q) {
        const double l = chol[q][r];
        for (int k = 0; k < kMaxN; ++k) v[k] -= l * Xs[q][k];
      }
      for (int k = 0; k < kMaxN; ++k) Xs[r][k] = v[k] * inv_diag[r];
    }
    for (int r = 0; r < kU; ++r) {
      for (int k = 0; k < kMaxN; ++k) V(r, k) = Xs[r][k];
    }
    // Modified Gram-Schmidt.
    for (int k = 0; k < kMaxN; ++k) {
      for (int l = 0; l < k; ++l) V.col(k) -= V.col(l).dot(V.col(k)) * V.col(l);
      const double norm = V.col(k).norm();
      if (!(norm > 0) || !std::isfinite(norm)) return false;
      V.col(k) /= norm;
    }
  }
  // No Rayleigh-Ritz step: with Gram-Schmidt in column order this is
  // orthogonal iteration, whose k-th column converges to the k-th smallest
  // eigenvector (a 4x4 eigensolver here cost 14% of EPnP).
  // Distances between control points, and L: |sum_k beta_k dv_k|^2 as a
  // linear function of the products beta_k beta_l (k <= l).
  constexpr int kProducts = kMaxN * (kMaxN + 1) / 2;
  Eigen::Matrix<double, kPairs, kProducts> L;
  Eigen::Matrix<double, kPairs, 1> rho;
  Eigen::Matrix<double, 3, kMaxN> dv[kPairs];
  {
    int pair = 0;
    for (int a = 0; a < K; ++a) {
      for (int b = a + 1; b < K; ++b, ++pair) {
        rho(pair) = (cw[a] - cw[b]).squaredNorm();
        for (int k = 0; k < kMaxN; ++k) {
          dv[pair].col(k) = V.template block<3, 1>(3 * a, k) - V.template block<3, 1>(3 * b, k);
        }
        int col = 0;
        for (int k = 0; k < kMaxN; ++k) {
          for (int l = k; l < kMaxN; ++l, ++col) {
            L(pair, col) = (k == l ? 1.0 : 2.0) * dv[pair].col(k).dot(dv[pair].col(l));
          }
        }
      }
    }
  }
  auto product_index = [](int k, int l) {  // k <= l
    return k * kMaxN - k * (k - 1) / 2 + (l - k);
  };

  double best_cost = std::numeric_limits<double>::infinity();
  bool found = false;
  thread_local std::vector<Eigen::Vector3d> Xc;
  Xc.resize(n);
  for (int N = 1; N <= kMaxN; ++N) {
    // Linearized initial betas from the products that involve beta_1 (and
    // for small N all products), as in the paper / OpenCV.
    Eigen::Matrix<double, kMaxN, 1> beta = Eigen::Matrix<double, kMaxN, 1>::Zero();
    {
      int cols[kProducts];
      int num_cols = 0;
      const bool all_products = N * (N + 1) / 2 <= kPairs;
      for (int k = 0; k < N; ++k) {
        for (int l = k; l < N; ++l) {
          if (all_products || k == 0) cols[num_cols++] = product_index(k, l);
        }
      }
      Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kProducts, 1> prod(num_cols);
      if (N == 1) {
        // One unknown: closed-form least squares (the common exact-data path).
        const double denom = L.col(0).squaredNorm();
        if (!(denom > 0)) continue;
        prod(0) = L.col(0).dot(rho) / denom;
      } else {
        Eigen::Matrix<double, kPairs, Eigen::Dynamic, 0, kPairs, kProducts> Lsub(kPairs, num_cols);
        for (int c = 0; c < num_cols; ++c) Lsub.col(c) = L.col(cols[c]);
        prod = Lsub.colPivHouseholderQr().solve(rho);
      }
      if (!AllFinite(prod)) continue;
      // prod[0] = beta1^2 and prod[k] = beta1 beta_{k+1} for k < N (both when
      // only the beta_1 products are used and when all are, in that order).
      const double b1 = std::sqrt(std::abs(prod(0)));
      if (!(b1 > 0)) continue;
      beta(0) = b1;
      for (int k = 1; k < N; ++k) beta(k) = prod(k) / b1;
    }
    // Gauss-Newton on the N betas: sum_pairs (|sum beta_k dv_k|^2 - rho)^2
    // (fixed-size normal equations; beta_k = 0 for k >= N).
    for (int it = 0; it < 8; ++it) {
      Eigen::Matrix<double, kMaxN, kMaxN> JtJ = Eigen::Matrix<double, kMaxN, kMaxN>::Zero();
      Eigen::Matrix<double, kMaxN, 1> Jtr = Eigen::Matrix<double, kMaxN, 1>::Zero();
      for (int pair = 0; pair < kPairs; ++pair) {
        const Eigen::Vector3d diff = dv[pair] * beta;
        const double r = diff.squaredNorm() - rho(pair);
        Eigen::Matrix<double, kMaxN, 1> J = Eigen::Matrix<double, kMaxN, 1>::Zero();
        for (int k = 0; k < N; ++k) J(k) = 2 * diff.dot(dv[pair].col(k));
        JtJ += J * J.transpose();
        Jtr += J * r;
      }
      for (int k = N; k < kMaxN; ++k) JtJ(k, k) = 1;  // inactive betas stay 0
      const Eigen::Matrix<double, kMaxN, 1> step = JtJ.ldlt().solve(-Jtr);
      if (!AllFinite(step)) break;
      beta += step;
      if (step.norm() < 1e-13 * beta.norm()) break;
    }
    // Camera-frame control points and points.
    const Eigen::Matrix<double, kU, 1> cc = V.leftCols(N) * beta.head(N);
    double side = 0;
    for (size_t i = 0; i < n; ++i) {
      Xc[i].setZero();
      for (int j = 0; j < K; ++j) Xc[i] += alphas[i](j) * cc.template segment<3>(3 * j);
      side += residuals.d[i].dot(Xc[i]);
    }
    if (side < 0) {
      for (auto& p : Xc) p = -p;
    }
    Rigid3d candidate;
    if (!RigidFromPoints(X, Xc.data(), &candidate)) continue;
    const double cost = residuals.Cost(X, candidate);
    if (cost < best_cost) {
      best_cost = cost;
      *cam_from_world = candidate;
      found = true;
    }
    // An exact fit (noise-free data, 1-dimensional kernel) cannot improve.
    if (best_cost < 1e-24 * n) break;
  }
  return found;
}

}  // namespace

int EPnP(const std::vector<Eigen::Vector3d>& rays_in_cam,
         const std::vector<Eigen::Vector3d>& points3D_in_world,
         std::vector<Rigid3d>* cams_from_world) {
  cams_from_world->clear();
  const size_t n = points3D_in_world.size();
  if (n < 4 || rays_in_cam.size() != n) return 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    if (!AllFinite(points3D_in_world[i]) || !AllFinite(rays_in_cam[i]) ||
        !(rays_in_cam[i].squaredNorm() > 0)) {
      return 0;
    }
    centroid += points3D_in_world[i];
  }
  centroid /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& X : points3D_in_world) cov += (X - centroid) * (X - centroid).transpose();
  cov /= n;
  // Closed-form 3x3 eigen-decomposition: the principal axes only need to be
  // a well-conditioned basis, not accurate eigenvectors.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  // Eigenvalues ascending; principal axes largest first.
  const Eigen::Vector3d ev = eig.eigenvalues();
  if (!(ev(2) > 0) || !(ev(1) > 1e-8 * ev(2))) return 0;  // repeated or collinear
  Eigen::Matrix3d axes;
  axes << eig.eigenvectors().col(2), eig.eigenvectors().col(1), eig.eigenvectors().col(0);
  const Eigen::Vector3d extents(std::sqrt(ev(2)), std::sqrt(ev(1)), std::sqrt(std::max(ev(0), 0.0)));
  const bool planar = extents(2) < 1e-4 * extents(0);
  const RayResiduals residuals(rays_in_cam);
  Rigid3d cam_from_world;
  bool ok = planar ? EPnPWithControlPoints<3>(rays_in_cam, points3D_in_world, centroid, axes,
                                                   extents, residuals, &cam_from_world)
                         : EPnPWithControlPoints<4>(rays_in_cam, points3D_in_world, centroid, axes,
                                                   extents, residuals, &cam_from_world);
  // With 4 or 5 general points the EPnP kernel has dimension 4 or 2 and the
  // linearized betas are only approximations; Gauss-Newton from them can
  // settle in a wrong basin. The P3P solutions of the first three points,
  // scored on all points, are exact candidates there (a deviation from the
  // paper that makes the minimal-ish cases exact on exact data).
  double best_cost = ok ? residuals.Cost(points3D_in_world, cam_from_world)
                        : std::numeric_limits<double>::infinity();
  if (!planar && n < 6) {
    thread_local std::vector<Rigid3d> p3p;
    P3P({rays_in_cam[0], rays_in_cam[1], rays_in_cam[2]},
        {points3D_in_world[0], points3D_in_world[1], points3D_in_world[2]}, &p3p);
    for (const Rigid3d& candidate : p3p) {
      const double cost = residuals.Cost(points3D_in_world, candidate);
      if (cost < best_cost) {
        best_cost = cost;
        cam_from_world = candidate;
        ok = true;
      }
    }
  }
  if (!ok) return 0;
  residuals.Refine(points3D_in_world, &cam_from_world, 5);
  if (!cam_from_world.AllFinite()) return 0;
  cams_from_world->push_back(cam_from_world);
  return 1;
}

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
