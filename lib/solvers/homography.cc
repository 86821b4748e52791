#include "lib/solvers/homography.h"

#include <Eigen/LU>
#include <Eigen/SVD>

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

// Exactly four points: H = B2 B1^-1 with B = [p1 p2 p3] diag(l),
// l = [p1 p2 p3]^-1 p4 (the map from the canonical projective basis).
// Written to avoid divisions (a third of the time in the first version):
// each set is only centred (translation), the collinearity threshold scales
// with the squared spread, and the diagonal ratio l2 / l1 is replaced by a
// proportional product.
int Homography4Minimal(const std::vector<Eigen::Vector2d>& points1,
                       const std::vector<Eigen::Vector2d>& points2,
                       std::vector<Eigen::Matrix3d>* Hs) {
  Eigen::Vector3d p[2][4];
  Eigen::Vector2d c[2];
  const std::vector<Eigen::Vector2d>* sets[2] = {&points1, &points2};
  // Triple determinants are twice triangle areas; relative to the squared
  // mean |coordinate| (spread / 8)^2 a fixed threshold detects collinearity.
  constexpr double kCollinear = 1e-9;
  double l[2][3];
  for (int k = 0; k < 2; ++k) {
    const auto& pts = *sets[k];
    c[k] = 0.25 * (pts[0] + pts[1] + pts[2] + pts[3]);
    double spread = 0;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector2d d = pts[i] - c[k];
      spread += std::abs(d.x()) + std::abs(d.y());
      p[k][i] << d, 1.0;
    }
    if (!(spread > 0) || !std::isfinite(spread)) return 0;
    const double threshold = kCollinear * (spread * spread * (1.0 / 64.0));
    const double d123 = Det3(p[k][0], p[k][1], p[k][2]);
    const double d423 = Det3(p[k][3], p[k][1], p[k][2]);
    const double d143 = Det3(p[k][0], p[k][3], p[k][2]);
    const double d124 = Det3(p[k][0], p[k][1], p[k][3]);
    if (!(std::abs(d123) > threshold) || !(std::abs(d423) > threshold) ||
        !(std::abs(d143) > threshold) || !(std::abs(d124) > threshold)) {
      return 0;
    }
    l[k][0] = d423;
    l[k][1] = d143;
    l[k][2] = d124;
  }
  Eigen::Matrix3d M2;
  M2 << p[1][0], p[1][1], p[1][2];
  // adj(M1) = det(M1) M1^-1; the overall scale is irrelevant.
  Eigen::Matrix3d adj1;
  adj1.row(0) = p[0][1].cross(p[0][2]).transpose();
  adj1.row(1) = p[0][2].cross(p[0][0]).transpose();
  adj1.row(2) = p[0][0].cross(p[0][1]).transpose();
  // diag(l2_i / l1_i) up to the common factor l1_0 l1_1 l1_2.
  const Eigen::Vector3d ratio(l[1][0] * l[0][1] * l[0][2], l[1][1] * l[0][0] * l[0][2],
                              l[1][2] * l[0][0] * l[0][1]);
  const Eigen::Matrix3d Hn = M2 * ratio.asDiagonal() * adj1;
  // Undo the centring: H = T2^-1 Hn T1 with T = [I -c; 0 1].
  Eigen::Matrix3d H = Hn;
  // Hn T1: last column -= Hn_{:,0:2} c1.
  H.col(2) -= Hn.leftCols<2>() * c[0];
  // T2^-1 (H): rows 0, 1 += c2 * row 2.
  H.row(0) += c[1].x() * H.row(2);
  H.row(1) += c[1].y() * H.row(2);
  return Finalize(H, Hs) ? 1 : 0;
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
  Eigen::JacobiSVD<Eigen::Matrix3d> svd0(H_in);
  const Eigen::Vector3d s0 = svd0.singularValues();
  if (!(s0(2) > 1e-12 * s0(0))) return 0;
  Eigen::Matrix3d H = H_in / s0(1);
  if (H.determinant() < 0) H = -H;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  Eigen::Matrix3d V = svd.matrixV();
  if (V.determinant() < 0) V = -V;
  const double s1_sq = s(0) * s(0), s3_sq = s(2) * s(2);
  if (s1_sq - s3_sq < 1e-12) {
    // H^T H = I: pure rotation, the plane is not observable.
    cam2_from_cam1->emplace_back(Eigen::Quaterniond(ProjectToRotation(H)).normalized(),
                                 Eigen::Vector3d::Zero());
    normals->push_back(Eigen::Vector3d::Zero());
    return 1;
  }
  const Eigen::Vector3d v1 = V.col(0), v2 = V.col(1), v3 = V.col(2);
  const double a = std::sqrt(std::max(1.0 - s3_sq, 0.0)), b = std::sqrt(std::max(s1_sq - 1.0, 0.0));
  const double denom = std::sqrt(s1_sq - s3_sq);
  const Eigen::Vector3d u[2] = {(a * v1 + b * v3) / denom, (a * v1 - b * v3) / denom};
  for (int k = 0; k < 2; ++k) {
    Eigen::Matrix3d U, W;
    U << v2, u[k], v2.cross(u[k]);
    const Eigen::Vector3d Hv2 = H * v2, Hu = H * u[k];
    W << Hv2, Hu, Hv2.cross(Hu);
    const Eigen::Matrix3d R = ProjectToRotation(W * U.transpose());
    const Eigen::Vector3d n = v2.cross(u[k]).normalized();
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
