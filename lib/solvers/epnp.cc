// EPnP with its Kabsch/Procrustes step and Gauss-Newton pose polish
// (lib/solvers/pose.h).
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

// Kabsch: the rigid (R, t) minimizing sum |points_in_cam - (R X + t)|^2, given
// the centroid of the world points.
bool RigidFromPoints(const std::vector<Eigen::Vector3d>& points_in_world,
                     const Eigen::Vector3d& centroid_in_world, const Eigen::Vector3d* points_in_cam,
                     Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  const size_t n = points_in_world.size();
  double cc[3] = {0, 0, 0};
  for (size_t i = 0; i < n; ++i) {
    for (int u = 0; u < 3; ++u) cc[u] += points_in_cam[i](u);
  }
  for (int u = 0; u < 3; ++u) cc[u] /= n;
  double s[3][3] = {};
  for (size_t i = 0; i < n; ++i) {
    double dw[3], dc[3];
    for (int u = 0; u < 3; ++u) {
      dw[u] = points_in_world[i](u) - centroid_in_world(u);
      dc[u] = points_in_cam[i](u) - cc[u];
    }
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) s[r][c] += dc[r] * dw[c];
    }
  }
  Eigen::Matrix3d S;
  double sum = 0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      S(r, c) = s[r][c];
      sum += s[r][c];
    }
  }
  if (!std::isfinite(sum)) return false;
  *R = NearestRotation(S);
  for (int u = 0; u < 3; ++u) {
    (*t)(u) = cc[u] - ((*R)(u, 0) * centroid_in_world(0) + (*R)(u, 1) * centroid_in_world(1) +
                       (*R)(u, 2) * centroid_in_world(2));
  }
  return std::isfinite(R->sum() + t->sum());
}

// Tangent-plane residuals (b1.p, b2.p) / (d.p), about the angular error, and
// their Gauss-Newton refinement over (rotation increment, translation).
struct RayResiduals {
  // Per-thread buffers reused across calls: no heap allocation once warm
  // (EPnP is called in RANSAC inner loops).
  std::vector<Eigen::Vector3d>& d;
  static std::vector<Eigen::Vector3d>& Buffer(int k) {
    thread_local std::vector<Eigen::Vector3d> buffers[3];
    return buffers[k];
  }
  explicit RayResiduals(const std::vector<Eigen::Vector3d>& rays) : d(Buffer(0)) {
    d.resize(rays.size());
    for (size_t i = 0; i < rays.size(); ++i) {
      const double x = rays[i](0), y = rays[i](1), z = rays[i](2);
      const double inv = 1.0 / std::sqrt(x * x + y * y + z * z);
      d[i] = Eigen::Vector3d(x * inv, y * inv, z * inv);
    }
  }
  // e1^2 + e2^2 = |d x p|^2 / (d.p)^2 for any orthonormal tangent basis, so
  // the cost needs no basis (building one per ray was a tenth of EPnP). The
  // cross product, unlike |p|^2 - (d.p)^2, keeps tiny errors accurate.
  double Cost(const std::vector<Eigen::Vector3d>& X, const Eigen::Matrix3d& R,
              const Eigen::Vector3d& t) const {
    const double r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2);
    const double r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2);
    const double r20 = R(2, 0), r21 = R(2, 1), r22 = R(2, 2);
    const double t0 = t(0), t1 = t(1), t2 = t(2);
    double cost = 0;
    for (size_t i = 0; i < X.size(); ++i) {
      const double x0 = X[i](0), x1 = X[i](1), x2 = X[i](2);
      const double p0 = r00 * x0 + r01 * x1 + r02 * x2 + t0;
      const double p1 = r10 * x0 + r11 * x1 + r12 * x2 + t1;
      const double p2 = r20 * x0 + r21 * x1 + r22 * x2 + t2;
      const double d0 = d[i](0), d1 = d[i](1), d2 = d[i](2);
      const double z = d0 * p0 + d1 * p1 + d2 * p2;
      // Behind the camera: the maximal tangent error plus the depth deficit.
      if (!(z > 0)) {
        cost += 1e6 + p0 * p0 + p1 * p1 + p2 * p2;
        continue;
      }
      const double c0 = d1 * p2 - d2 * p1, c1 = d2 * p0 - d0 * p2, c2 = d0 * p1 - d1 * p0;
      cost += (c0 * c0 + c1 * c1 + c2 * c2) / (z * z);
    }
    return cost;
  }
  double Cost(const std::vector<Eigen::Vector3d>& X, const Rigid3d& cam_from_world) const {
    return Cost(X, cam_from_world.rotation.toRotationMatrix(), cam_from_world.translation);
  }
  // From cam_from_world with the given Cost.
  void Refine(const std::vector<Eigen::Vector3d>& X, double cost, Rigid3d* cam_from_world,
              int iterations) const {
    // Already an exact fit (RMS tangent error below 1e-12 rad, as on
    // noise-free data): a Gauss-Newton step cannot improve it, and building
    // the normal equations was a fifth of EPnP.
    if (cost < 1e-24 * X.size()) return;
    std::vector<Eigen::Vector3d>& b1 = Buffer(1);
    std::vector<Eigen::Vector3d>& b2 = Buffer(2);
    b1.resize(d.size());
    b2.resize(d.size());
    for (size_t i = 0; i < d.size(); ++i) solvers_internal::TangentBasis(d[i], &b1[i], &b2[i]);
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

// V <- (L L^T)^-1 V for C columns at once, in place (rows of C contiguous
// values: each factor entry is loaded once per row and the column loop
// vectorizes; one column at a time was a quarter of EPnP).
template <int kU, int C>
inline void CholeskySolveInPlace(const double (&chol)[kU][kU], const double (&inv_diag)[kU],
                                 double (&v)[kU][C]) {
  for (int r = 0; r < kU; ++r) {
    double y[C];
    for (int k = 0; k < C; ++k) y[k] = v[r][k];
    for (int q = 0; q < r; ++q) {
      const double l = chol[r][q];
      for (int k = 0; k < C; ++k) y[k] -= l * v[q][k];
    }
    for (int k = 0; k < C; ++k) v[r][k] = y[k] * inv_diag[r];
  }
  for (int r = kU - 1; r >= 0; --r) {
    double y[C];
    for (int k = 0; k < C; ++k) y[k] = v[r][k];
    for (int q = r + 1; q < kU; ++q) {
      const double l = chol[q][r];
      for (int k = 0; k < C; ++k) y[k] -= l * v[q][k];
    }
    for (int k = 0; k < C; ++k) v[r][k] = y[k] * inv_diag[r];
  }
}

// v <- (L L^T)^-1 v for one vector: forward substitution as dot products and
// back substitution as updates, both along contiguous rows of L. Fully
// unrolled (the pragmas; bounds are constant once the outer loop is): the
// short variable-length loops cost 6 instructions per multiply-add.
template <int kU>
inline void CholeskySolveInPlace(const double (&chol)[kU][kU], const double (&inv_diag)[kU],
                                 double (&v)[kU]) {
#pragma GCC unroll 16
  for (int r = 0; r < kU; ++r) {
    double y = v[r];
#pragma GCC unroll 16
    for (int q = 0; q < r; ++q) y -= chol[r][q] * v[q];
    v[r] = y * inv_diag[r];
  }
#pragma GCC unroll 16
  for (int r = kU - 1; r >= 0; --r) {
    const double y = v[r] * inv_diag[r];
    v[r] = y;
#pragma GCC unroll 16
    for (int q = 0; q < r; ++q) v[q] -= chol[r][q] * y;
  }
}

// EPnP with K control points (4 general, 3 planar): unknowns are the 3K
// camera-frame control-point coordinates, found in the steps of the paper
// (Lepetit, Moreno-Noguer and Fua, "EPnP", IJCV 2009): the normal matrix of
// the barycentric system, its kernel vectors, the betas that combine them for
// a kernel of dimension N = 1..kMaxN, and for each the pose by Procrustes,
// the cheapest kept. On success, *cost is residuals.Cost of *cam_from_world.
template <int K>
class EPnPWithControlPoints {
 public:
  EPnPWithControlPoints(const std::vector<Eigen::Vector3d>& X, const Eigen::Vector3d& centroid,
                        const Eigen::Matrix3d& axes, const Eigen::Vector3d& extents, const RayResiduals& residuals)
      : X_(X), centroid_(centroid), residuals_(residuals), n_(X.size()) {
    // World control points: centroid and centroid + extent * axis.
    cw_[0] = centroid;
    for (int j = 1; j < K; ++j) cw_[j] = centroid + extents(j - 1) * axes.col(j - 1);
    for (int j = 0; j < K - 1; ++j) {
      for (int u = 0; u < 3; ++u) scaled_axes_[j][u] = axes(u, j) / extents(j);
    }
  }

  bool Solve(Rigid3d* cam_from_world, double* cost) {
    cam_from_world_ = cam_from_world;
    if (!BuildNormalMatrix() || !FactorShifted() || !IterateFirstKernelVector()) return false;
    TryOneKernelVector();
    // An exact fit (noise-free data, 1-dimensional kernel) cannot improve.
    if (!(best_cost_ < 1e-24 * n_)) {
      Eigen::Matrix<double, kU, kMaxN> V;
      if (IterateKernelBasis(&V)) TrySeveralKernelVectors(V);
    }
    *cost = best_cost_;
    return found_;
  }

 private:
  static constexpr int kU = 3 * K;
  static constexpr int kPairs = K * (K - 1) / 2;
  static constexpr int kBlocks = K * (K + 1) / 2;
  static constexpr int kMaxN = K == 4 ? 4 : 3;
  static constexpr int kIterations = 3;
  static constexpr int kProducts = kMaxN * (kMaxN + 1) / 2;

  // Barycentric coordinates and the normal matrix M^T M. The two rows of
  // point i are alpha^T (x) b1^T and alpha^T (x) b2^T, so their contribution
  // is (alpha alpha^T) (x) (b1 b1^T + b2 b2^T) = (alpha alpha^T) (x) (I - d d^T):
  // K (K + 1) / 2 symmetric 3 x 3 blocks, each a multiple of I minus a
  // multiple of the 6 distinct entries of d d^T (a 12 x 12 rank-1 update per
  // point was a sixth of EPnP). False if not finite.
  bool BuildNormalMatrix() {
    thread_local std::vector<Eigen::Matrix<double, K, 1>> alphas;
    alphas.resize(n_);
    alphas_ = &alphas;
    double aat[kBlocks] = {};
    double add[6][kBlocks] = {};
    for (size_t i = 0; i < n_; ++i) {
      const double dX0 = X_[i](0) - centroid_(0), dX1 = X_[i](1) - centroid_(1), dX2 = X_[i](2) - centroid_(2);
      double a[K];
      double sum = 0;
      for (int j = 1; j < K; ++j) {
        a[j] = scaled_axes_[j - 1][0] * dX0 + scaled_axes_[j - 1][1] * dX1 + scaled_axes_[j - 1][2] * dX2;
        sum += a[j];
      }
      a[0] = 1 - sum;
      for (int j = 0; j < K; ++j) alphas[i](j) = a[j];
      const double d0 = residuals_.d[i](0), d1 = residuals_.d[i](1), d2 = residuals_.d[i](2);
      const double dd[6] = {d0 * d0, d0 * d1, d0 * d2, d1 * d1, d1 * d2, d2 * d2};
      double aa[kBlocks];
      int b = 0;
      for (int j = 0; j < K; ++j) {
        for (int k = j; k < K; ++k, ++b) aa[b] = a[j] * a[k];
      }
      // Contiguous block index innermost: the loops vectorize.
      for (int b = 0; b < kBlocks; ++b) aat[b] += aa[b];
      for (int e = 0; e < 6; ++e) {
        for (int b = 0; b < kBlocks; ++b) add[e][b] += dd[e] * aa[b];
      }
    }
    static constexpr int kSym[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
    double sum = 0;
    int b = 0;
    for (int j = 0; j < K; ++j) {
      for (int k = j; k < K; ++k, ++b) {
        for (int u = 0; u < 3; ++u) {
          for (int v = 0; v < 3; ++v) {
            const double value = (u == v ? aat[b] : 0.0) - add[kSym[u][v]][b];
            MtM_[3 * j + u][3 * k + v] = value;
            MtM_[3 * k + v][3 * j + u] = value;
            sum += value;
          }
        }
      }
    }
    return std::isfinite(sum);
  }

  // Cholesky L L^T of MtM + shift I, the shift 1e-12 trace(MtM) for the
  // inverse iteration below; hand-written (Eigen's solve with a matrix
  // right-hand side takes its blocked GEMM/TRSM paths at this size), fully
  // unrolled like the solves. False if not positive definite.
  bool FactorShifted() {
    double trace = 0;
    for (int u = 0; u < kU; ++u) trace += MtM_[u][u];
    const double shift = 1e-12 * trace;
#pragma GCC unroll 16
    for (int c = 0; c < kU; ++c) {
      double d = MtM_[c][c] + shift;
#pragma GCC unroll 16
      for (int k = 0; k < c; ++k) d -= chol_[c][k] * chol_[c][k];
      if (!(d > 0)) return false;
      chol_[c][c] = std::sqrt(d);
      const double inv = 1.0 / chol_[c][c];
      inv_diag_[c] = inv;
#pragma GCC unroll 16
      for (int r = c + 1; r < kU; ++r) {
        double v = MtM_[r][c];
#pragma GCC unroll 16
        for (int k = 0; k < c; ++k) v -= chol_[r][k] * chol_[c][k];
        chol_[r][c] = v * inv;
      }
    }
    return true;
  }

  // Fixed, generic start vectors of the kernel iteration.
  static const Eigen::Matrix<double, kU, kMaxN>& Start() {
    static const Eigen::Matrix<double, kU, kMaxN> start = [] {
      Eigen::Matrix<double, kU, kMaxN> m;
      for (int r = 0; r < kU; ++r) {
        for (int k = 0; k < kMaxN; ++k) m(r, k) = std::cos(1.0 + 0.7 * r + 2.3 * k * r + k);
      }
      return m;
    }();
    return start;
  }

  // The kernel vectors v_1..v_N, smallest eigenvalues first. A full 12 x 12
  // eigen-decomposition was 60% of the solver; only the kMaxN smallest
  // eigenvectors are needed, so: subspace (block inverse) iteration with a
  // tiny shift, which converges at (l_k + mu) / (l_{kMaxN+1} + mu) per step,
  // at once for the exact-data kernel. Inaccuracy in the higher vectors only
  // affects the initial betas, which are refined, and the pose is refined at
  // the end. With Gram-Schmidt in column order this is orthogonal iteration,
  // whose k-th column converges to the k-th smallest eigenvector and depends
  // only on columns 1..k (no Rayleigh-Ritz step: a 4x4 eigensolver here cost
  // 14% of EPnP). So v_1 is iterated alone first, keeping its iterates for
  // the others: on exact data the N = 1 candidate is exact and they are never
  // needed.
  bool IterateFirstKernelVector() {
    double v[kU];
    for (int r = 0; r < kU; ++r) v[r] = Start()(r, 0);
    for (int it = 0; it < kIterations; ++it) {
      CholeskySolveInPlace<kU>(chol_, inv_diag_, v);
      double norm2 = 0;
      for (int r = 0; r < kU; ++r) norm2 += v[r] * v[r];
      const double norm = std::sqrt(norm2);
      if (!(norm > 0) || !std::isfinite(norm)) return false;
      const double inv = 1.0 / norm;
      for (int r = 0; r < kU; ++r) v1_[it][r] = v[r] *= inv;
    }
    return true;
  }

  // v_2..v_kMaxN: the same orthogonal iteration against the stored v_1
  // iterates; V gets v_1..v_kMaxN as columns.
  bool IterateKernelBasis(Eigen::Matrix<double, kU, kMaxN>* V) const {
    double w[kU][kMaxN - 1];
    for (int r = 0; r < kU; ++r) {
      for (int k = 1; k < kMaxN; ++k) w[r][k - 1] = Start()(r, k);
    }
    for (int it = 0; it < kIterations; ++it) {
      CholeskySolveInPlace<kU, kMaxN - 1>(chol_, inv_diag_, w);
      // Modified Gram-Schmidt.
      for (int k = 0; k < kMaxN - 1; ++k) {
        double dot = 0;
        for (int r = 0; r < kU; ++r) dot += v1_[it][r] * w[r][k];
        for (int r = 0; r < kU; ++r) w[r][k] -= dot * v1_[it][r];
        for (int l = 0; l < k; ++l) {
          dot = 0;
          for (int r = 0; r < kU; ++r) dot += w[r][l] * w[r][k];
          for (int r = 0; r < kU; ++r) w[r][k] -= dot * w[r][l];
        }
        double norm2 = 0;
        for (int r = 0; r < kU; ++r) norm2 += w[r][k] * w[r][k];
        const double norm = std::sqrt(norm2);
        if (!(norm > 0) || !std::isfinite(norm)) return false;
        const double inv = 1.0 / norm;
        for (int r = 0; r < kU; ++r) w[r][k] *= inv;
      }
    }
    for (int r = 0; r < kU; ++r) {
      (*V)(r, 0) = v1_[kIterations - 1][r];
      for (int k = 1; k < kMaxN; ++k) (*V)(r, k) = w[r][k - 1];
    }
    return true;
  }

  // N = 1: beta from the distances rho between control points, |beta dv|^2 =
  // rho, linearized in beta^2, then Gauss-Newton on beta (scalar code for the
  // common exact-data path). Sets rho_ for the other kernel dimensions.
  void TryOneKernelVector() {
    const double* v = v1_[kIterations - 1];
    double L0[kPairs];
    double L0L0 = 0, L0rho = 0;
    int pair = 0;
    for (int a = 0; a < K; ++a) {
      for (int b = a + 1; b < K; ++b, ++pair) {
        rho_[pair] = (cw_[a] - cw_[b]).squaredNorm();
        double l = 0;
        for (int u = 0; u < 3; ++u) {
          const double dv = v[3 * a + u] - v[3 * b + u];
          l += dv * dv;
        }
        L0[pair] = l;
        L0L0 += l * l;
        L0rho += l * rho_[pair];
      }
    }
    const double prod = L0rho / L0L0;
    double beta = std::sqrt(std::abs(prod));
    if (!(L0L0 > 0 && std::isfinite(prod) && beta > 0)) return;
    for (int it = 0; it < 8; ++it) {
      double JtJ = 0, Jtr = 0;
      for (int p = 0; p < kPairs; ++p) {
        const double r = beta * beta * L0[p] - rho_[p];
        const double J = 2 * beta * L0[p];
        JtJ += J * J;
        Jtr += J * r;
      }
      const double step = -Jtr / JtJ;
      if (!std::isfinite(step)) break;
      beta += step;
      if (std::abs(step) < 1e-13 * std::abs(beta)) break;
    }
    double cc[kU];
    for (int r = 0; r < kU; ++r) cc[r] = beta * v[r];
    TryControlPoints(cc);
  }

  // N = 2..kMaxN: L maps the products beta_k beta_l (k <= l) to the squared
  // control-point distances |sum_k beta_k dv_k|^2; linearized initial betas
  // from the products that involve beta_1 (for small N all products), as in
  // the paper and OpenCV, then Gauss-Newton on the N betas.
  void TrySeveralKernelVectors(const Eigen::Matrix<double, kU, kMaxN>& V) {
    Eigen::Matrix<double, kPairs, kProducts> L;
    Eigen::Matrix<double, 3, kMaxN> dv[kPairs];
    int pair = 0;
    for (int a = 0; a < K; ++a) {
      for (int b = a + 1; b < K; ++b, ++pair) {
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
    for (int N = 2; N <= kMaxN; ++N) {
      Eigen::Matrix<double, kMaxN, 1> beta;
      if (!InitialBetas(L, N, &beta)) continue;
      RefineBetas(dv, N, &beta);
      const Eigen::Matrix<double, kU, 1> cc = V.leftCols(N) * beta.head(N);
      TryControlPoints(cc.data());
      if (best_cost_ < 1e-24 * n_) break;
    }
  }

  // Linearized betas for kernel dimension N (zero beyond N); false if the
  // least-squares solve fails or beta_1 vanishes.
  bool InitialBetas(const Eigen::Matrix<double, kPairs, kProducts>& L, int N,
                    Eigen::Matrix<double, kMaxN, 1>* beta) const {
    const auto product_index = [](int k, int l) {  // k <= l
      return k * kMaxN - k * (k - 1) / 2 + (l - k);
    };
    int cols[kProducts];
    int num_cols = 0;
    const bool all_products = N * (N + 1) / 2 <= kPairs;
    for (int k = 0; k < N; ++k) {
      for (int l = k; l < N; ++l) {
        if (all_products || k == 0) cols[num_cols++] = product_index(k, l);
      }
    }
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kProducts, 1> prod(num_cols);
    Eigen::Matrix<double, kPairs, Eigen::Dynamic, 0, kPairs, kProducts> Lsub(kPairs, num_cols);
    for (int c = 0; c < num_cols; ++c) Lsub.col(c) = L.col(cols[c]);
    prod = Lsub.colPivHouseholderQr().solve(Eigen::Map<const Eigen::Matrix<double, kPairs, 1>>(rho_));
    if (!AllFinite(prod)) return false;
    // prod[0] = beta1^2 and prod[k] = beta1 beta_{k+1} for k < N (both when
    // only the beta_1 products are used and when all are, in that order).
    const double b1 = std::sqrt(std::abs(prod(0)));
    if (!(b1 > 0)) return false;
    beta->setZero();
    (*beta)(0) = b1;
    for (int k = 1; k < N; ++k) (*beta)(k) = prod(k) / b1;
    return true;
  }

  // Gauss-Newton on the N betas: sum_pairs (|sum beta_k dv_k|^2 - rho)^2
  // (fixed-size normal equations; beta_k = 0 for k >= N).
  void RefineBetas(const Eigen::Matrix<double, 3, kMaxN> (&dv)[kPairs], int N,
                   Eigen::Matrix<double, kMaxN, 1>* beta) const {
    for (int it = 0; it < 8; ++it) {
      Eigen::Matrix<double, kMaxN, kMaxN> JtJ = Eigen::Matrix<double, kMaxN, kMaxN>::Zero();
      Eigen::Matrix<double, kMaxN, 1> Jtr = Eigen::Matrix<double, kMaxN, 1>::Zero();
      for (int pair = 0; pair < kPairs; ++pair) {
        const Eigen::Vector3d diff = dv[pair] * *beta;
        const double r = diff.squaredNorm() - rho_[pair];
        Eigen::Matrix<double, kMaxN, 1> J = Eigen::Matrix<double, kMaxN, 1>::Zero();
        for (int k = 0; k < N; ++k) J(k) = 2 * diff.dot(dv[pair].col(k));
        JtJ += J * J.transpose();
        Jtr += J * r;
      }
      for (int k = N; k < kMaxN; ++k) JtJ(k, k) = 1;  // inactive betas stay 0
      const Eigen::Matrix<double, kMaxN, 1> step = JtJ.ldlt().solve(-Jtr);
      if (!AllFinite(step)) break;
      *beta += step;
      if (step.norm() < 1e-13 * beta->norm()) break;
    }
  }

  // Camera-frame points from the control points cc (3K values), sign fixed
  // by positive depth, then Procrustes; kept if cheaper than the best so far.
  void TryControlPoints(const double* cc) {
    thread_local std::vector<Eigen::Vector3d> Xc;
    Xc.resize(n_);
    const std::vector<Eigen::Matrix<double, K, 1>>& alphas = *alphas_;
    double side = 0;
    for (size_t i = 0; i < n_; ++i) {
      double p[3] = {0, 0, 0};
      for (int j = 0; j < K; ++j) {
        const double a = alphas[i](j);
        for (int u = 0; u < 3; ++u) p[u] += a * cc[3 * j + u];
      }
      Xc[i] = Eigen::Vector3d(p[0], p[1], p[2]);
      side += residuals_.d[i](0) * p[0] + residuals_.d[i](1) * p[1] + residuals_.d[i](2) * p[2];
    }
    if (side < 0) {
      for (auto& p : Xc) p = -p;
    }
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    if (!RigidFromPoints(X_, centroid_, Xc.data(), &R, &t)) return;
    const double candidate_cost = residuals_.Cost(X_, R, t);
    if (candidate_cost < best_cost_) {
      const Rigid3d candidate(Eigen::Quaterniond(R).normalized(), t);
      if (!candidate.AllFinite()) return;
      best_cost_ = candidate_cost;
      *cam_from_world_ = candidate;
      found_ = true;
    }
  }

  const std::vector<Eigen::Vector3d>& X_;
  const Eigen::Vector3d& centroid_;
  const RayResiduals& residuals_;
  const size_t n_;
  Eigen::Vector3d cw_[K];
  double scaled_axes_[K - 1][3];
  const std::vector<Eigen::Matrix<double, K, 1>>* alphas_ = nullptr;
  double MtM_[kU][kU];
  double chol_[kU][kU], inv_diag_[kU];
  double v1_[kIterations][kU];  // The iterates of v_1.
  double rho_[kPairs];
  Rigid3d* cam_from_world_ = nullptr;
  double best_cost_ = std::numeric_limits<double>::infinity();
  bool found_ = false;
};

}  // namespace

int EPnP(const std::vector<Eigen::Vector3d>& rays_in_cam,
         const std::vector<Eigen::Vector3d>& points3D_in_world,
         std::vector<Rigid3d>* cams_from_world) {
  cams_from_world->clear();
  const size_t n = points3D_in_world.size();
  if (n < 4 || rays_in_cam.size() != n) return 0;
  double sum[3] = {0, 0, 0};
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& X = points3D_in_world[i];
    const Eigen::Vector3d& x = rays_in_cam[i];
    // (v - v == 0) is false for infinities and NaNs.
    if (!(X(0) - X(0) == 0 && X(1) - X(1) == 0 && X(2) - X(2) == 0 && x(0) - x(0) == 0 &&
          x(1) - x(1) == 0 && x(2) - x(2) == 0) ||
        !(x(0) * x(0) + x(1) * x(1) + x(2) * x(2) > 0)) {
      return 0;
    }
    for (int u = 0; u < 3; ++u) sum[u] += X(u);
  }
  const Eigen::Vector3d centroid(sum[0] / n, sum[1] / n, sum[2] / n);
  double c00 = 0, c01 = 0, c02 = 0, c11 = 0, c12 = 0, c22 = 0;
  for (const auto& X : points3D_in_world) {
    const double x0 = X(0) - centroid(0), x1 = X(1) - centroid(1), x2 = X(2) - centroid(2);
    c00 += x0 * x0;
    c01 += x0 * x1;
    c02 += x0 * x2;
    c11 += x1 * x1;
    c12 += x1 * x2;
    c22 += x2 * x2;
  }
  Eigen::Matrix3d cov;
  cov << c00, c01, c02, c01, c11, c12, c02, c12, c22;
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
  double best_cost = std::numeric_limits<double>::infinity();
  bool ok = planar ? EPnPWithControlPoints<3>(points3D_in_world, centroid, axes, extents, residuals)
                         .Solve(&cam_from_world, &best_cost)
                   : EPnPWithControlPoints<4>(points3D_in_world, centroid, axes, extents, residuals)
                         .Solve(&cam_from_world, &best_cost);
  if (!ok) best_cost = std::numeric_limits<double>::infinity();
  // With 4 or 5 general points the EPnP kernel has dimension 4 or 2 and the
  // linearized betas are only approximations; Gauss-Newton from them can
  // settle in a wrong basin. The P3P solutions of the first three points,
  // scored on all points, are exact candidates there (a deviation from the
  // paper that makes the minimal-ish cases exact on exact data).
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
  residuals.Refine(points3D_in_world, best_cost, &cam_from_world, 5);
  if (!cam_from_world.AllFinite()) return 0;
  cams_from_world->push_back(cam_from_world);
  return 1;
}

}  // namespace mvg
