// Nister's five-point solver. See essential.h for the equations.
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "lib/solvers/essential.h"
#include "lib/solvers/linear_internal.h"

namespace mvg {
namespace {

// Monomials of degree <= 3 in (x, y, z), in Nister's column order: the first
// ten are eliminated by Gauss-Jordan; the last ten are
// x*{z^2, z, 1}, y*{z^2, z, 1}, {z^3, z^2, z, 1}.
constexpr int kCubicExp[20][3] = {
    {3, 0, 0}, {0, 3, 0}, {2, 1, 0}, {1, 2, 0}, {2, 0, 1}, {2, 0, 0}, {0, 2, 1},
    {0, 2, 0}, {1, 1, 1}, {1, 1, 0}, {1, 0, 2}, {1, 0, 1}, {1, 0, 0}, {0, 1, 2},
    {0, 1, 1}, {0, 1, 0}, {0, 0, 3}, {0, 0, 2}, {0, 0, 1}, {0, 0, 0}};
// Linear [x, y, z, 1] and quadratic monomials.
constexpr int kLinExp[4][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}};
constexpr int kQuadExp[10][3] = {{2, 0, 0}, {0, 2, 0}, {0, 0, 2}, {1, 1, 0}, {1, 0, 1},
                                 {0, 1, 1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}};

template <int N>
constexpr int FindExp(const int (&table)[N][3], int a, int b, int c) {
  for (int i = 0; i < N; ++i) {
    if (table[i][0] == a && table[i][1] == b && table[i][2] == c) return i;
  }
  return -1;
}

struct ProductTables {
  int lin_lin[4][4];
  int quad_lin[10][4];
  constexpr ProductTables() : lin_lin(), quad_lin() {
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) {
        lin_lin[i][j] = FindExp(kQuadExp, kLinExp[i][0] + kLinExp[j][0],
                                kLinExp[i][1] + kLinExp[j][1], kLinExp[i][2] + kLinExp[j][2]);
      }
    }
    for (int i = 0; i < 10; ++i) {
      for (int j = 0; j < 4; ++j) {
        quad_lin[i][j] = FindExp(kCubicExp, kQuadExp[i][0] + kLinExp[j][0],
                                 kQuadExp[i][1] + kLinExp[j][1], kQuadExp[i][2] + kLinExp[j][2]);
      }
    }
  }
};
constexpr ProductTables kTables;

using Lin = std::array<double, 4>;
using Quad = std::array<double, 10>;
using Cubic = std::array<double, 20>;

inline void AddLinLin(const Lin& a, const Lin& b, double scale, Quad* out) {
  for (int i = 0; i < 4; ++i) {
    const double ai = scale * a[i];
    for (int j = 0; j < 4; ++j) (*out)[kTables.lin_lin[i][j]] += ai * b[j];
  }
}
// sum_k q[k] (x) l[k] for K quadratic-linear pairs: the products are
// grouped by the linear monomial j first, r_j = sum_k l[k][j] q[k] (ten
// coefficients at a time, which vectorizes), and each r_j times its
// monomial is then only an index shift into the cubic.
template <int K>
inline Cubic SumQuadLin(const Quad (&q)[K], const Lin (&l)[K], const double (&scale)[K]) {
  alignas(16) double r[4][10] = {};
  for (int j = 0; j < 4; ++j) {
    for (int k = 0; k < K; ++k) {
      const double w = scale[k] * l[k][j];
      for (int i = 0; i < 10; ++i) r[j][i] += w * q[k][i];
    }
  }
  Cubic out{};
#pragma GCC unroll 10
  for (int i = 0; i < 10; ++i) {
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) out[kTables.quad_lin[i][j]] += r[j][i];
  }
  return out;
}

// Polynomials in z, coefficient k multiplies z^k.
template <int D>
using ZPoly = std::array<double, D + 1>;

template <int A, int B>
inline ZPoly<A + B> Mul(const ZPoly<A>& a, const ZPoly<B>& b) {
  ZPoly<A + B> c{};
  for (int i = 0; i <= A; ++i) {
    for (int j = 0; j <= B; ++j) c[i + j] += a[i] * b[j];
  }
  return c;
}
template <int D>
inline ZPoly<D> Sub(const ZPoly<D>& a, const ZPoly<D>& b) {
  ZPoly<D> c;
  for (int i = 0; i <= D; ++i) c[i] = a[i] - b[i];
  return c;
}
template <int D>
inline ZPoly<D> Add(const ZPoly<D>& a, const ZPoly<D>& b) {
  ZPoly<D> c;
  for (int i = 0; i <= D; ++i) c[i] = a[i] + b[i];
  return c;
}
template <int D>
inline double Eval(const double* p, double z) {
  double v = p[D];
  for (int i = D - 1; i >= 0; --i) v = v * z + p[i];
  return v;
}

// ---- Real roots of a polynomial of degree <= 10 by Sturm sequences. ----
constexpr int kMaxDeg = 10;

struct Sturm {
  double p[kMaxDeg + 2][kMaxDeg + 1];  // p[k] has degree deg[k], p[k][i] * z^i
  int deg[kMaxDeg + 2];
  int num = 0;
  // In the generic case every remainder has degree one less than its
  // divisor and p[k - 1] = (qa[k] z + qb[k]) p[k] - scale[k] p[k + 1]: the
  // sequence is evaluated by this three-term recurrence (4 flops per element
  // instead of a Horner pass over each polynomial).
  bool recurrence = false;
  double qa[kMaxDeg + 1], qb[kMaxDeg + 1], scale[kMaxDeg + 1];
};

inline double EvalDyn(const double* p, int d, double z) {
  double v = p[d];
  for (int i = d - 1; i >= 0; --i) v = v * z + p[i];
  return v;
}

// Number of sign changes in the sequence at z, zeros skipped.
inline int SignChanges(const Sturm& s, double z) {
  if (s.recurrence) {
    // From the constant end up (stable, like Clenshaw's recurrence):
    // p[k - 1] = (qa[k] z + qb[k]) p[k] - scale[k] p[k + 1]. Branch-free
    // count (the signs are unpredictable): an interior zero has neighbours
    // of exactly opposite signs (p[k - 1] = -scale[k] p[k + 1] there), which
    // is one change once the zero is skipped; a zero p[0] (z is a root) is
    // skipped by the pairwise test alone.
    const int n = s.num - 1;
    double next = s.p[n][0], cur = s.p[n - 1][1] * z + s.p[n - 1][0];
    auto sign = [](double v) { return static_cast<int>(v > 0) - static_cast<int>(v < 0); };
    int s_next = sign(next), s_cur = sign(cur);
    int changes = (s_next * s_cur < 0) + (n - 1 >= 1 ? (s_cur == 0) : 0);
    for (int k = n - 1; k >= 1; --k) {
      const double prev = (s.qa[k] * z + s.qb[k]) * cur - s.scale[k] * next;
      const int s_prev = sign(prev);
      changes += (s_prev * s_cur < 0) + (k - 1 >= 1 ? (s_prev == 0) : 0);
      next = cur;
      cur = prev;
      s_cur = s_prev;
    }
    return changes;
  }
  int changes = 0;
  double last = 0;
  for (int k = 0; k < s.num; ++k) {
    const double v = EvalDyn(s.p[k], s.deg[k], z);
    if (v == 0) continue;
    if (last != 0 && ((v > 0) != (last > 0))) ++changes;
    last = v;
  }
  return changes;
}

// Builds the Sturm sequence of the monic polynomial c (degree d).
inline void BuildSturm(const double* c, int d, Sturm* s) {
  for (int i = 0; i <= d; ++i) s->p[0][i] = c[i];
  s->deg[0] = d;
  for (int i = 1; i <= d; ++i) s->p[1][i - 1] = i * c[i];
  s->deg[1] = d - 1;
  s->num = 2;
  bool recurrence = true;
  while (s->deg[s->num - 1] > 0) {
    const double* a = s->p[s->num - 2];
    const double* b = s->p[s->num - 1];
    const int da = s->deg[s->num - 2], db = s->deg[s->num - 1];
    double r[kMaxDeg + 1];
    for (int i = 0; i <= da; ++i) r[i] = a[i];
    // Polynomial remainder of a / b; the quotient's coefficients are kept
    // for the recurrence when it is linear.
    double quotient[2] = {0, 0};
    for (int k = da; k >= db; --k) {
      const double q = r[k] / b[db];
      if (k - db < 2) quotient[k - db] = q;
      for (int i = 0; i <= db; ++i) r[k - db + i] -= q * b[i];
      r[k] = 0;
    }
    int dr = db - 1;
    double scale = 0;
    for (int i = 0; i <= dr; ++i) scale = std::max(scale, std::abs(r[i]));
    double bscale = 0;
    for (int i = 0; i <= db; ++i) bscale = std::max(bscale, std::abs(b[i]));
    while (dr >= 0 && std::abs(r[dr]) <= 1e-13 * bscale) --dr;
    if (dr < 0) break;  // Multiple root: the sequence ends at the gcd.
    double* out = s->p[s->num];
    // Negated remainder, scaled to unit max coefficient (scaling by a
    // positive number keeps the sign pattern).
    for (int i = 0; i <= dr; ++i) out[i] = -r[i] / scale;
    if (da != db + 1 || dr != db - 1) recurrence = false;
    const int k = s->num - 1;
    s->qa[k] = quotient[1];
    s->qb[k] = quotient[0];
    s->scale[k] = scale;
    s->deg[s->num] = dr;
    ++s->num;
  }
  s->recurrence = recurrence && s->deg[s->num - 1] == 0;
}

// A root of p in (lo, hi) where flo = p(lo) and fhi = p(hi) differ in sign:
// Newton from the regula falsi point, safeguarded as in rtsafe (Numerical
// Recipes): a step that leaves the bracket, or does not halve the previous
// one (the slow linear phase of Newton far from a root of a degree-10
// polynomial), is replaced by bisection. It stops at a relative step of
// 1e-12 (the caller's Newton polish on the unscaled polynomial takes it to
// full precision) or when p(x) is within the rounding error of its
// evaluation, where further steps only bounce.
inline double RefineRoot(const double* p, int d, double lo, double hi, double flo, double fhi) {
  double x = lo - flo * (hi - lo) / (fhi - flo);
  if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
  double last_step = hi - lo;
  for (int it = 0; it < 100; ++it) {
    const double ax = std::abs(x);
    double f = p[d], df = 0, bound = std::abs(p[d]);
    for (int i = d - 1; i >= 0; --i) {
      df = df * x + f;
      f = f * x + p[i];
      bound = bound * ax + std::abs(p[i]);
    }
    if (std::abs(f) <= 2 * d * std::numeric_limits<double>::epsilon() * bound) return x;
    if ((f > 0) == (flo > 0)) {
      lo = x;
      flo = f;
    } else {
      hi = x;
    }
    const double step = f / df;
    double xn = x - step;
    if (!(xn > lo && xn < hi) || !(2 * std::abs(step) <= last_step)) {
      xn = 0.5 * (lo + hi);
      last_step = 0.5 * (hi - lo);
    } else {
      if (std::abs(step) <= 1e-12 * std::max(1.0, ax)) return xn;
      last_step = std::abs(step);
    }
    x = xn;
    if (hi - lo <= 1e-15 * std::max(1.0, std::abs(x))) break;
  }
  return x;
}

void Isolate(const Sturm& s, double lo, double hi, int n_lo, int n_hi, int depth, double* roots,
             int* num_roots) {
  const int count = n_lo - n_hi;
  if (count <= 0) return;
  if (count == 1) {
    const double flo = EvalDyn(s.p[0], s.deg[0], lo), fhi = EvalDyn(s.p[0], s.deg[0], hi);
    if ((flo > 0) != (fhi > 0) || flo == 0 || fhi == 0) {
      roots[(*num_roots)++] = RefineRoot(s.p[0], s.deg[0], lo, hi, flo, fhi);
      return;
    }
  }
  const double mid = 0.5 * (lo + hi);
  if (depth > 60 || hi - lo < 1e-14 * std::max(1.0, std::abs(mid))) {
    roots[(*num_roots)++] = mid;  // Cluster of roots (or a multiple root).
    return;
  }
  const int n_mid = SignChanges(s, mid);
  Isolate(s, lo, mid, n_lo, n_mid, depth + 1, roots, num_roots);
  Isolate(s, mid, hi, n_mid, n_hi, depth + 1, roots, num_roots);
}

// Real roots of sum c[i] z^i, i <= d <= 10.
int RealRoots(const double* c_in, int d, double* roots) {
  while (d > 0 && std::abs(c_in[d]) <= 1e-14 * std::abs(c_in[0])) --d;
  if (d <= 0 || c_in[d] == 0) return 0;
  // Substitute z = scale * w with scale^d |c_d| = |c_0| so that the
  // coefficients are balanced: Sturm sequences of polynomials whose roots
  // are far from 1 lose real roots to cancellation otherwise.
  double scale = 1.0;
  if (c_in[0] != 0) scale = std::pow(std::abs(c_in[0] / c_in[d]), 1.0 / d);
  if (!(scale > 0) || !std::isfinite(scale)) scale = 1.0;
  double c[kMaxDeg + 1];
  double power = 1.0;
  for (int i = 0; i <= d; ++i, power *= scale) c[i] = c_in[i] * power;
  const double lead = c[d];
  for (int i = 0; i <= d; ++i) c[i] /= lead;
  // Bound on the magnitude of the roots: the smallest power of two above
  // the positive root of z^d - sum |c_i| z^i (Cauchy). Balanced, the roots'
  // magnitudes multiply to 1, so the search starts at 1; this is typically
  // 2-8 where 1 + max |c_i| is 2^7 (the bisection depth drops accordingly).
  double bound = 1.0, bound_d = 1.0;  // bound^d
  const double step_d = std::ldexp(1.0, d);
  while (std::isfinite(bound_d)) {
    double sum = std::abs(c[d - 1]);
    for (int i = d - 2; i >= 0; --i) sum = sum * bound + std::abs(c[i]);
    if (sum < bound_d) break;
    bound *= 2;
    bound_d *= step_d;
  }
  if (!std::isfinite(bound_d)) return 0;
  Sturm s;
  BuildSturm(c, d, &s);
  int num_roots = 0;
  Isolate(s, -bound, bound, SignChanges(s, -bound), SignChanges(s, bound), 0, roots, &num_roots);
  // Back to z, with Newton polishing on the original polynomial.
  for (int r = 0; r < num_roots; ++r) {
    double z = roots[r] * scale;
    for (int it = 0; it < 2; ++it) {
      double f = c_in[d], df = 0;
      for (int i = d - 1; i >= 0; --i) {
        df = df * z + f;
        f = f * z + c_in[i];
      }
      if (df == 0) break;
      const double zn = z - f / df;
      if (!std::isfinite(zn) || std::abs(zn - z) > 1e-6 * std::max(1.0, std::abs(z))) break;
      z = zn;
    }
    roots[r] = z;
  }
  return num_roots;
}

// Gauss-Newton on the ten cubic constraints in their reduced form
// [I | G] m(x, y, z) = 0 (row r: mono_r + x gx_r(z) + y gy_r(z) + g1_r(z)):
// the hidden-variable elimination to the degree-10 polynomial and the
// back-substitution through B(z) each lose digits when B(z) is
// ill-conditioned; two or three steps restore full precision. Scalar code:
// the residuals and the 10x3 Jacobian cost ~25 flops per row.
// Returns the final residual relative to |[I G]| |m| (scale-free).
struct Residuals {
  double r[10], J[10][3];
  double cost, mono_norm2;
};

inline void Evaluate(const double (&G)[10][10], double x, double y, double z, Residuals* out) {
  const double x2 = x * x, y2 = y * y, z2 = z * z, xy = x * y, xz = x * z, yz = y * z;
  // Leading monomials x^3, y^3, x^2y, xy^2, x^2z, x^2, y^2z, y^2, xyz, xy
  // and their gradients.
  const double f[10] = {x2 * x, y2 * y, x2 * y, x * y2, x2 * z, x2, y2 * z, y2, xy * z, xy};
  const double fx[10] = {3 * x2, 0, 2 * xy, y2, 2 * xz, 2 * x, 0, 0, yz, y};
  const double fy[10] = {0, 3 * y2, x2, 2 * xy, 0, 0, 2 * yz, 2 * y, xz, x};
  const double fz[10] = {0, 0, 0, 0, x2, 0, y2, 0, xy, 0};
  double cost = 0;
  for (int r = 0; r < 10; ++r) {
    const double* g = G[r];
    const double gx = (g[0] * z + g[1]) * z + g[2];
    const double gy = (g[3] * z + g[4]) * z + g[5];
    const double g1 = ((g[6] * z + g[7]) * z + g[8]) * z + g[9];
    const double dgx = 2 * g[0] * z + g[1], dgy = 2 * g[3] * z + g[4];
    const double dg1 = (3 * g[6] * z + 2 * g[7]) * z + g[8];
    const double res = f[r] + x * gx + y * gy + g1;
    out->r[r] = res;
    out->J[r][0] = fx[r] + gx;
    out->J[r][1] = fy[r] + gy;
    out->J[r][2] = fz[r] + x * dgx + y * dgy + dg1;
    cost += res * res;
  }
  out->cost = cost;
  // |m|^2 over all 20 monomials.
  double m2 = 0;
  for (double v : f) m2 += v * v;
  const double zz = z2 * z2;
  m2 += (x2 + y2) * (zz + z2 + 1) + zz * z2 + zz + z2 + 1;
  out->mono_norm2 = m2;
}

// The ten cubic constraints at E itself, det(E) and
// 2 E E^T E - tr(E E^T) E, relative to |E|^3 (scale-free).
inline double EssentialResidual(const Eigen::Matrix3d& E) {
  const Eigen::Matrix3d EEt = E * E.transpose();
  const double trace = EEt.trace();
  const Eigen::Matrix3d C = 2 * EEt * E - trace * E;
  const double det = E.determinant();
  const double norm2 = E.squaredNorm();
  return std::sqrt((C.squaredNorm() + det * det) / (norm2 * norm2 * norm2));
}

inline double PolishRoot(const double (&G)[10][10], double g_norm, double* x, double* y, double* z) {
  Residuals cur, next;
  Evaluate(G, *x, *y, *z, &cur);
  auto relative = [&](const Residuals& e) { return std::sqrt(e.cost / e.mono_norm2) / g_norm; };
  for (int it = 0; it < 4; ++it) {
    if (relative(cur) < 1e-15) break;  // already at rounding level
    // Normal equations J^T J step = -J^T r, solved by Cramer's rule.
    double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0, b0 = 0, b1 = 0, b2 = 0;
    for (int r = 0; r < 10; ++r) {
      const double j0 = cur.J[r][0], j1 = cur.J[r][1], j2 = cur.J[r][2], res = cur.r[r];
      a00 += j0 * j0;
      a01 += j0 * j1;
      a02 += j0 * j2;
      a11 += j1 * j1;
      a12 += j1 * j2;
      a22 += j2 * j2;
      b0 -= j0 * res;
      b1 -= j1 * res;
      b2 -= j2 * res;
    }
    const double c00 = a11 * a22 - a12 * a12, c01 = a02 * a12 - a01 * a22,
                 c02 = a01 * a12 - a02 * a11;
    const double det = a00 * c00 + a01 * c01 + a02 * c02;
    if (!(std::abs(det) > 0)) break;
    const double c11 = a00 * a22 - a02 * a02, c12 = a01 * a02 - a00 * a12,
                 c22 = a00 * a11 - a01 * a01;
    const double inv = 1.0 / det;
    const double s0 = (c00 * b0 + c01 * b1 + c02 * b2) * inv;
    const double s1 = (c01 * b0 + c11 * b1 + c12 * b2) * inv;
    const double s2 = (c02 * b0 + c12 * b1 + c22 * b2) * inv;
    if (!std::isfinite(s0 + s1 + s2)) break;
    const double nx = *x + s0, ny = *y + s1, nz = *z + s2;
    Evaluate(G, nx, ny, nz, &next);
    if (!(next.cost < cur.cost)) break;
    *x = nx;
    *y = ny;
    *z = nz;
    const bool converged = next.cost > 0.25 * cur.cost;
    cur = next;
    if (converged || s0 * s0 + s1 * s1 + s2 * s2 < 1e-30 * (nx * nx + ny * ny + nz * nz)) break;
  }
  return relative(cur);
}

// Monomials of kCubicExp at (x, y, z) and their gradients.
inline void Monomials(const Eigen::Vector3d& p, Eigen::Matrix<double, 20, 1>* m,
                      Eigen::Matrix<double, 20, 3>* dm) {
  double pw[3][4];
  for (int k = 0; k < 3; ++k) {
    pw[k][0] = 1;
    for (int e = 1; e < 4; ++e) pw[k][e] = pw[k][e - 1] * p(k);
  }
  for (int i = 0; i < 20; ++i) {
    const int* e = kCubicExp[i];
    (*m)(i) = pw[0][e[0]] * pw[1][e[1]] * pw[2][e[2]];
    (*dm)(i, 0) = e[0] ? e[0] * pw[0][e[0] - 1] * pw[1][e[1]] * pw[2][e[2]] : 0.0;
    (*dm)(i, 1) = e[1] ? e[1] * pw[0][e[0]] * pw[1][e[1] - 1] * pw[2][e[2]] : 0.0;
    (*dm)(i, 2) = e[2] ? e[2] * pw[0][e[0]] * pw[1][e[1]] * pw[2][e[2] - 1] : 0.0;
  }
}

// Gauss-Newton on the original ten cubic constraints A m(x, y, z) = 0, for
// the roots whose reduced form was not accurate enough (see the caller).
// Returns the final residual relative to |A| |m| (scale-free).
inline double PolishRootFull(const Eigen::Matrix<double, 10, 20>& A, Eigen::Vector3d* xyz) {
  Eigen::Matrix<double, 20, 1> m;
  Eigen::Matrix<double, 20, 3> dm;
  Monomials(*xyz, &m, &dm);
  Eigen::Matrix<double, 10, 1> r = A * m;
  double cost = r.squaredNorm();
  const double a_norm = A.norm();
  auto relative = [&]() { return std::sqrt(cost) / (a_norm * m.norm()); };
  for (int it = 0; it < 4; ++it) {
    if (relative() < 1e-15) break;  // already at rounding level
    const Eigen::Matrix<double, 10, 3> J = A * dm;
    const Eigen::Vector3d step = (J.transpose() * J).ldlt().solve(-J.transpose() * r);
    if (!step.allFinite()) break;
    const Eigen::Vector3d candidate = *xyz + step;
    Eigen::Matrix<double, 20, 1> m_new;
    Eigen::Matrix<double, 20, 3> dm_new;
    Monomials(candidate, &m_new, &dm_new);
    const Eigen::Matrix<double, 10, 1> r_new = A * m_new;
    const double new_cost = r_new.squaredNorm();
    if (!(new_cost < cost)) break;
    *xyz = candidate;
    m = m_new;
    dm = dm_new;
    r = r_new;
    const bool converged = new_cost > 0.25 * cost;
    cost = new_cost;
    if (converged || step.norm() < 1e-15 * xyz->norm()) break;
  }
  return relative();
}

}  // namespace

int EssentialMatrix5Point(const std::vector<Eigen::Vector3d>& rays1,
                          const std::vector<Eigen::Vector3d>& rays2,
                          std::vector<Eigen::Matrix3d>* Es) {
  Es->clear();
  if (rays1.size() != 5 || rays2.size() != 5) return 0;
  Eigen::Matrix<double, 9, 5> At;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector3d x1 = rays1[i].normalized(), x2 = rays2[i].normalized();
    At.col(i) << x2(0) * x1(0), x2(0) * x1(1), x2(0) * x1(2), x2(1) * x1(0), x2(1) * x1(1),
        x2(1) * x1(2), x2(2) * x1(0), x2(2) * x1(1), x2(2) * x1(2);
  }
  Eigen::Matrix<double, 9, 4> basis;
  if (!solvers_internal::NullSpaceOfTransposed<9, 5>(At, &basis)) return 0;

  // E = x X + y Y + z Z + W, entry (i, j) as a linear polynomial [x, y, z, 1].
  Lin E[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 4; ++k) E[i][j][k] = basis(3 * i + j, k);
    }
  }
  // E E^T and its trace.
  Quad EEt[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      EEt[i][j].fill(0);
      for (int k = 0; k < 3; ++k) AddLinLin(E[i][k], E[j][k], 1.0, &EEt[i][j]);
      if (j != i) EEt[j][i] = EEt[i][j];
    }
  }
  Quad trace{};
  for (int k = 0; k < 10; ++k) trace[k] = EEt[0][0][k] + EEt[1][1][k] + EEt[2][2][k];

  Eigen::Matrix<double, 10, 20> A;
  // Row 0: det(E) by cofactor expansion along the first row.
  {
    Quad minor[3];
    const int c1[3] = {1, 0, 0}, c2[3] = {2, 2, 1};
    for (int j = 0; j < 3; ++j) {
      minor[j].fill(0);
      AddLinLin(E[1][c1[j]], E[2][c2[j]], 1.0, &minor[j]);
      AddLinLin(E[1][c2[j]], E[2][c1[j]], -1.0, &minor[j]);
    }
    const Cubic det = SumQuadLin<3>(minor, E[0], {1.0, -1.0, 1.0});
    for (int k = 0; k < 20; ++k) A(0, k) = det[k];
  }
  // Rows 1..9: 2 E E^T E - tr(E E^T) E = (2 E E^T - tr(E E^T) I) E = 0.
  for (int i = 0; i < 3; ++i) {
    Quad Q[3];
    for (int k = 0; k < 3; ++k) {
      for (int c = 0; c < 10; ++c) Q[k][c] = 2 * EEt[i][k][c] - (k == i ? trace[c] : 0.0);
    }
    for (int j = 0; j < 3; ++j) {
      const Lin column[3] = {E[0][j], E[1][j], E[2][j]};
      const Cubic c = SumQuadLin<3>(Q, column, {1.0, 1.0, 1.0});
      for (int k = 0; k < 20; ++k) A(1 + 3 * i + j, k) = c[k];
    }
  }

  // Gauss-Jordan with partial pivoting to [I | G] (hand-written: Eigen's LU
  // solve with 10 right-hand sides goes through its blocked GEMM paths and
  // cost a quarter of the solver). Both blocks are updated in whole aligned
  // rows of 10, which vectorize: the left block's entries at and left of
  // the pivot column are not kept (they are never read again).
  alignas(16) double G[10][10];
  {
    alignas(16) double L[10][10];
    for (int r = 0; r < 10; ++r) {
      for (int c = 0; c < 10; ++c) {
        L[r][c] = A(r, c);
        G[r][c] = A(r, 10 + c);
      }
    }
    const double scale = A.leftCols<10>().cwiseAbs().maxCoeff();
    if (!(scale > 0) || !std::isfinite(scale)) return 0;
    for (int c = 0; c < 10; ++c) {
      int pivot = c;
      for (int r = c + 1; r < 10; ++r) {
        if (std::abs(L[r][c]) > std::abs(L[pivot][c])) pivot = r;
      }
      if (!(std::abs(L[pivot][c]) > 1e-13 * scale)) return 0;
      if (pivot != c) {
        for (int k = c; k < 10; ++k) std::swap(L[c][k], L[pivot][k]);
        for (int k = 0; k < 10; ++k) std::swap(G[c][k], G[pivot][k]);
      }
      const double inv = 1.0 / L[c][c];
      for (int k = 0; k < 10; ++k) {
        L[c][k] *= inv;
        G[c][k] *= inv;
      }
      for (int r = 0; r < 10; ++r) {
        if (r == c) continue;
        const double f = L[r][c];
        for (int k = 0; k < 10; ++k) {
          L[r][k] -= f * L[c][k];
          G[r][k] -= f * G[c][k];
        }
      }
    }
  }

  // Row r reads mono_r + x (G0 z^2 + G1 z + G2) + y (G3 z^2 + G4 z + G5)
  // + (G6 z^3 + G7 z^2 + G8 z + G9) = 0.
  // k = row4 - z row5, l = row6 - z row7, m = row8 - z row9 lose their
  // leading monomial and are x bx(z) + y by(z) + b1(z) with deg 3, 3, 4.
  ZPoly<3> bx[3], by[3];
  ZPoly<4> b1[3];
  for (int q = 0; q < 3; ++q) {
    const int r = 4 + 2 * q, s = 5 + 2 * q;
    bx[q] = {G[r][2], G[r][1] - G[s][2], G[r][0] - G[s][1], -G[s][0]};
    by[q] = {G[r][5], G[r][4] - G[s][5], G[r][3] - G[s][4], -G[s][3]};
    b1[q] = {G[r][9], G[r][8] - G[s][9], G[r][7] - G[s][8], G[r][6] - G[s][7], -G[s][6]};
  }
  // det [bx by b1] (rows q = 0, 1, 2), degree 10.
  const ZPoly<7> m0 = Sub<7>(Mul<3, 4>(by[1], b1[2]), Mul<3, 4>(by[2], b1[1]));
  const ZPoly<7> m1 = Sub<7>(Mul<3, 4>(bx[1], b1[2]), Mul<3, 4>(bx[2], b1[1]));
  const ZPoly<6> m2 = Sub<6>(Mul<3, 3>(bx[1], by[2]), Mul<3, 3>(bx[2], by[1]));
  const ZPoly<10> det = Add<10>(Sub<10>(Mul<3, 7>(bx[0], m0), Mul<3, 7>(by[0], m1)),
                                Mul<4, 6>(b1[0], m2));

  double g_norm2 = 10;  // |[I G]|^2
  for (int r = 0; r < 10; ++r) {
    for (int c = 0; c < 10; ++c) g_norm2 += G[r][c] * G[r][c];
  }
  const double g_norm = std::sqrt(g_norm2);

  double roots[kMaxDeg];
  const int num_roots = RealRoots(det.data(), 10, roots);
  for (int ri = 0; ri < num_roots; ++ri) {
    const double z = roots[ri];
    Eigen::Matrix3d B;
    for (int q = 0; q < 3; ++q) {
      B(q, 0) = Eval<3>(bx[q].data(), z);
      B(q, 1) = Eval<3>(by[q].data(), z);
      B(q, 2) = Eval<4>(b1[q].data(), z);
    }
    // [x, y, 1] spans the null space of B: the largest cross product of rows.
    const Eigen::Vector3d c01 = B.row(0).cross(B.row(1)), c02 = B.row(0).cross(B.row(2)),
                          c12 = B.row(1).cross(B.row(2));
    Eigen::Vector3d v = c01;
    if (c02.squaredNorm() > v.squaredNorm()) v = c02;
    if (c12.squaredNorm() > v.squaredNorm()) v = c12;
    if (!(std::abs(v(2)) > 1e-12 * v.norm())) continue;
    double x = v(0) / v(2), y = v(1) / v(2), zp = z;
    // E must satisfy the essential constraints to rounding level (relative
    // 1e-13); 79% of the roots do so straight from B(z). The others are
    // polished on the reduced constraints [I G] (cheap), and when the
    // Gauss-Jordan step was ill-conditioned G itself is off and that is
    // not enough (2% of roots): those are polished on the original
    // constraints A m = 0. Spurious roots (from an ill-conditioned B(z) or
    // Sturm clusters) do not satisfy A m = 0 even then; true ones do to
    // ~1e-14.
    constexpr double kTolerance = 1e-13;
    Eigen::Matrix3d Em;
    auto essential = [&](double ex, double ey, double ez) {
      for (int i = 0; i < 9; ++i) {
        Em(i / 3, i % 3) = basis(i, 0) * ex + basis(i, 1) * ey + basis(i, 2) * ez + basis(i, 3);
      }
    };
    essential(x, y, zp);
    if (!(EssentialResidual(Em) < kTolerance)) {
      PolishRoot(G, g_norm, &x, &y, &zp);
      essential(x, y, zp);
      if (!(EssentialResidual(Em) < kTolerance)) {
        Eigen::Vector3d xyz(x, y, zp);
        if (PolishRootFull(A, &xyz) > 1e-9) continue;
        essential(xyz(0), xyz(1), xyz(2));
      }
    }
    const double norm = Em.norm();
    if (!(norm > 0) || !std::isfinite(norm)) continue;
    Es->push_back(Em * (std::sqrt(2.0) / norm));
  }
  return static_cast<int>(Es->size());
}

}  // namespace mvg
