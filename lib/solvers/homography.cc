#include "lib/solvers/homography.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "lib/geometry/rotation.h"
#include "lib/solvers/linear_internal.h"

namespace mvg {

using solvers_internal::AllFinite;

namespace {

inline double Det3(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return a.dot(b.cross(c));
}

bool Finalize(Eigen::Matrix3d H, std::vector<Eigen::Matrix3d>* Hs) {
  const double n = H.norm();
  if (!(n > 0) || !AllFinite(H)) return false;
  H *= 1.0 / (H(2, 2) < 0 ? -n : n);
  Hs->push_back(H);
  return true;
}

// Two doubles processed together (GCC/Clang vector extension, SSE2 on
// x86-64, so portable flags): lane 0 is the first image, lane 1 the second.
// The two point sets of the minimal solver go through identical steps.
typedef double Pair __attribute__((vector_size(16)));

// Exactly four points: H = B2 B1^-1 with B = [p1 p2 p3] diag(l),
// l = [p1 p2 p3]^-1 p4 (the map from the canonical projective basis).
// Each set is centred, q = T p with T = [I -c; 0 1], which keeps pixel
// inputs well conditioned. With c_ij = x_i y_j - x_j y_i, the triple
// product det[q_a q_b q_c] of (x, y, 1) points (twice the signed triangle
// area) is c_ab + c_bc + c_ca. By Cramer, l = (d423, d143, d124) / d123
// and [q1 q2 q3]^-1 = adj / d123, so up to a common scale
// Hn = sum_i (l2_i / l1_i) q2_i adj1_i with adj1_i the rows of the
// adjugate of set 1; the ratio l2_i / l1_i is replaced by
// l2_i prod_{j != i} l1_j (no divisions). H = T2^-1 Hn T1 =
// sum_i r_i p2_i (adj1_i T1): the original second-image points, and T1
// folded into the adjugate rows. Collinearity: each triple product is
// compared with the mean squared centred coordinate times a fixed relative
// threshold (scale- and translation-invariant). Scalar code (Eigen's expression templates and a
// generic finalization were 5x the instructions).
int Homography4Minimal(const std::vector<Eigen::Vector2d>& points1,
                       const std::vector<Eigen::Vector2d>& points2,
                       std::vector<Eigen::Matrix3d>* Hs) {
  constexpr double kCollinear = 1e-9;
  const Eigen::Vector2d* p1 = points1.data();
  const Eigen::Vector2d* p2 = points2.data();
  Pair x[4], y[4];
  for (int i = 0; i < 4; ++i) {
    x[i] = Pair{p1[i].x(), p2[i].x()};
    y[i] = Pair{p1[i].y(), p2[i].y()};
  }
  const Pair cx = 0.25 * ((x[0] + x[1]) + (x[2] + x[3]));
  const Pair cy = 0.25 * ((y[0] + y[1]) + (y[2] + y[3]));
  Pair sum_sq = Pair{0.0, 0.0};
  for (int i = 0; i < 4; ++i) {
    x[i] -= cx;
    y[i] -= cy;
    sum_sq += x[i] * x[i] + y[i] * y[i];
  }
  const Pair c01 = x[0] * y[1] - x[1] * y[0];
  const Pair c02 = x[0] * y[2] - x[2] * y[0];
  const Pair c03 = x[0] * y[3] - x[3] * y[0];
  const Pair c12 = x[1] * y[2] - x[2] * y[1];
  const Pair c13 = x[1] * y[3] - x[3] * y[1];
  const Pair c23 = x[2] * y[3] - x[3] * y[2];
  const Pair d123 = c01 + c12 - c02;
  const Pair d423 = c12 + c23 - c13;
  const Pair d143 = c03 - c23 - c02;
  const Pair d124 = c01 + c13 - c03;
  // |d| > kCollinear * mean squared coordinate, compared squared. NaN or
  // infinite coordinates make the threshold NaN or infinite, and all points
  // equal make every d zero: the comparison fails in each case.
  const auto Min = [](Pair a, Pair b) { return a < b ? a : b; };
  const Pair min_d2 = Min(Min(d123 * d123, d423 * d423), Min(d143 * d143, d124 * d124));
  const Pair mean_sq = sum_sq * (1.0 / 8.0);
  const auto ok = min_d2 > (kCollinear * kCollinear) * (mean_sq * mean_sq);
  if (!ok[0] || !ok[1]) return 0;
  const double r0 = d423[1] * (d143[0] * d124[0]), r1 = d143[1] * (d423[0] * d124[0]),
               r2 = d124[1] * (d423[0] * d143[0]);
  // Rows of adj[q1 q2 q3] for q = (x, y, 1): q2 x q3, q3 x q1, q1 x q2,
  // times r_i, then times T1 (last entry -= first two . c1).
  double w[3][3];
  w[0][0] = r0 * (y[1][0] - y[2][0]);
  w[0][1] = r0 * (x[2][0] - x[1][0]);
  w[0][2] = r0 * c12[0];
  w[1][0] = r1 * (y[2][0] - y[0][0]);
  w[1][1] = r1 * (x[0][0] - x[2][0]);
  w[1][2] = -r1 * c02[0];
  w[2][0] = r2 * (y[0][0] - y[1][0]);
  w[2][1] = r2 * (x[1][0] - x[0][0]);
  w[2][2] = r2 * c01[0];
  for (int i = 0; i < 3; ++i) w[i][2] -= w[i][0] * cx[0] + w[i][1] * cy[0];
  // Rows 0 and 1 of H together: column c is sum_i w_ic (x2_i, y2_i).
  Pair p2xy[3];
  for (int i = 0; i < 3; ++i) p2xy[i] = Pair{p2[i].x(), p2[i].y()};
  Pair h01[3];
  double h2[3];
  Pair norm2_pair = Pair{0.0, 0.0};
  double norm2 = 0;
  for (int c = 0; c < 3; ++c) {
    h01[c] = w[0][c] * p2xy[0] + w[1][c] * p2xy[1] + w[2][c] * p2xy[2];
    h2[c] = w[0][c] + w[1][c] + w[2][c];
    norm2_pair += h01[c] * h01[c];
    norm2 += h2[c] * h2[c];
  }
  norm2 += norm2_pair[0] + norm2_pair[1];
  // Finite inputs that pass the collinearity test give a finite, non-zero
  // H unless the products overflow or underflow: norm2 catches both.
  if (!(norm2 > 0 && norm2 < std::numeric_limits<double>::max())) return 0;
  const double scale = (h2[2] < 0 ? -1.0 : 1.0) / std::sqrt(norm2);
  Hs->emplace_back();
  Eigen::Matrix3d& H = Hs->back();
  for (int c = 0; c < 3; ++c) {
    H(0, c) = scale * h01[c][0];
    H(1, c) = scale * h01[c][1];
    H(2, c) = scale * h2[c];
  }
  return 1;
}

}  // namespace

int Homography4Point(const std::vector<Eigen::Vector2d>& points1,
                     const std::vector<Eigen::Vector2d>& points2,
                     std::vector<Eigen::Matrix3d>* Hs) {
  Hs->clear();
  const size_t n = points1.size();
  if (n < 4 || points2.size() != n) return 0;
  if (n == 4) return Homography4Minimal(points1, points2, Hs);
  Eigen::Matrix3d T1, T2;
  if (!solvers_internal::HartleyNormalization(points1, &T1) ||
      !solvers_internal::HartleyNormalization(points2, &T2)) {
    return 0;
  }
  solvers_internal::RowQR<9> qr;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x1 = T1 * points1[i].homogeneous();
    const Eigen::Vector3d x2 = T2 * points2[i].homogeneous();
    Eigen::Matrix<double, 1, 9> r1, r2;
    r1 << x1.transpose(), 0, 0, 0, -x2(0) * x1.transpose();
    r2 << 0, 0, 0, x1.transpose(), -x2(1) * x1.transpose();
    qr.AddRow(r1);
    qr.AddRow(r2);
  }
  Eigen::Matrix<double, 9, 1> h;
  if (!qr.NullVector(&h)) return 0;
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  return Finalize(T2.inverse() * Hn * T1, Hs) ? 1 : 0;
}

int DecomposeHomography(const Eigen::Matrix3d& H_in, std::vector<Rigid3d>* cam2_from_cam1,
                        std::vector<Eigen::Vector3d>* normals) {
  cam2_from_cam1->clear();
  normals->clear();
  if (!AllFinite(H_in)) return 0;
  // Singular values and right singular vectors from the eigen-decomposition
  // of H^T H (eigenvalues s_i^2, ascending): one symmetric 3x3 solve instead
  // of a JacobiSVD (this and the rotations' SVDs were 4 SVDs per call).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(H_in.transpose() * H_in);
  if (eig.info() != Eigen::Success) return 0;
  const Eigen::Vector3d ev = eig.eigenvalues();
  if (!(ev(0) > 1e-14 * ev(2))) return 0;  // s3 / s1 > 1e-7
  // Scaled so that the middle singular value is 1, with det H > 0.
  const double scale = 1.0 / std::sqrt(ev(1));
  Eigen::Matrix3d H = H_in * scale;
  if (H.determinant() < 0) H = -H;
  const double s1_sq = ev(2) * scale * scale, s3_sq = ev(0) * scale * scale;
  if (s1_sq - s3_sq < 1e-12) {
    // H^T H = I: pure rotation, the plane is not observable.
    cam2_from_cam1->emplace_back(Eigen::Quaterniond(ProjectToRotation(H)).normalized(),
                                 Eigen::Vector3d::Zero());
    normals->push_back(Eigen::Vector3d::Zero());
    return 1;
  }
  const Eigen::Matrix3d& V = eig.eigenvectors();
  const Eigen::Vector3d v1 = V.col(2), v2 = V.col(1), v3 = V.col(0);
  const double a = std::sqrt(std::max(1.0 - s3_sq, 0.0)), b = std::sqrt(std::max(s1_sq - 1.0, 0.0));
  const double denom = std::sqrt(s1_sq - s3_sq);
  const Eigen::Vector3d u[2] = {(a * v1 + b * v3) / denom, (a * v1 - b * v3) / denom};
  for (int k = 0; k < 2; ++k) {
    // v2 and u keep their length under H, so R maps the orthonormal frame
    // U = [v2, u, v2 x u] to W = [H v2, H u, H v2 x H u]; W is
    // re-orthonormalized (Gram-Schmidt) against rounding, R = W U^T.
    const Eigen::Vector3d n = v2.cross(u[k]).normalized();
    Eigen::Matrix3d U, W;
    U << v2, u[k], n;
    const Eigen::Vector3d w1 = (H * v2).normalized();
    const Eigen::Vector3d Hu = H * u[k];
    const Eigen::Vector3d w2 = (Hu - w1.dot(Hu) * w1).normalized();
    W << w1, w2, w1.cross(w2);
    const Eigen::Matrix3d R = W * U.transpose();
    const Eigen::Vector3d t = (H - R) * n;
    const Eigen::Quaterniond q = Eigen::Quaterniond(R).normalized();
    if (!AllFinite(t) || !AllFinite(n)) continue;
    cam2_from_cam1->emplace_back(q, t);
    normals->push_back(n);
    cam2_from_cam1->emplace_back(q, -t);
    normals->push_back(-n);
  }
  return static_cast<int>(cam2_from_cam1->size());
}

}  // namespace mvg
