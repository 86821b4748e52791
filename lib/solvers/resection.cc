#include "lib/solvers/resection.h"

#include <Eigen/LU>
#include <Eigen/QR>

#include "lib/solvers/linear_internal.h"

namespace mvg {

using solvers_internal::AllFinite;

bool ResectionDlt(const std::vector<Eigen::Vector2d>& points2D_px,
                  const std::vector<Eigen::Vector3d>& points3D, Eigen::Matrix3x4d* P) {
  const size_t n = points2D_px.size();
  if (n < 6 || points3D.size() != n) return false;
  Eigen::Matrix3d T;
  if (!solvers_internal::HartleyNormalization(points2D_px, &T)) return false;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& X : points3D) centroid += X;
  centroid /= n;
  double mean_dist = 0;
  for (const auto& X : points3D) mean_dist += (X - centroid).norm();
  mean_dist /= n;
  if (!std::isfinite(mean_dist) || !(mean_dist > 1e-12 * (1 + centroid.norm()))) return false;
  const double s = std::sqrt(3.0) / mean_dist;
  Eigen::Matrix4d U = Eigen::Matrix4d::Identity();
  U.topLeftCorner<3, 3>() *= s;
  U.topRightCorner<3, 1>() = -s * centroid;

  solvers_internal::RowQR<12> qr;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x = T * points2D_px[i].homogeneous();
    const Eigen::Vector4d X = U * points3D[i].homogeneous();
    // [x]_x P X = 0, two independent rows (x has third coordinate 1).
    Eigen::Matrix<double, 1, 12> r1, r2;
    r1 << Eigen::RowVector4d::Zero(), -X.transpose(), x(1) * X.transpose();
    r2 << X.transpose(), Eigen::RowVector4d::Zero(), -x(0) * X.transpose();
    qr.AddRow(r1);
    qr.AddRow(r2);
  }
  Eigen::Matrix<double, 12, 1> p;
  if (!qr.NullVector(&p)) return false;
  Eigen::Matrix3x4d Pn;
  Pn << p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), p(8), p(9), p(10), p(11);
  Eigen::Matrix3x4d result = T.inverse() * Pn * U;
  const double norm = result.norm();
  if (!(norm > 0) || !AllFinite(result)) return false;
  result /= norm;
  if (result.leftCols<3>().determinant() < 0) result = -result;
  *P = result;
  return true;
}

bool DecomposeProjectionMatrix(const Eigen::Matrix3x4d& P_in, Eigen::Matrix3d* K,
                               Rigid3d* cam_from_world) {
  if (!AllFinite(P_in)) return false;
  Eigen::Matrix3x4d P = P_in;
  Eigen::Matrix3d M = P.leftCols<3>();
  const double det = M.determinant();
  const double scale = M.norm();
  if (!(std::abs(det) > 1e-14 * scale * scale * scale)) return false;
  if (det < 0) {
    P = -P;
    M = -M;
  }
  // RQ from QR of the flipped transpose: with J the exchange matrix,
  // (J M)^T = Q R  =>  M = (J R^T J) (J Q^T), J R^T J upper triangular.
  Eigen::Matrix3d J;
  J << 0, 0, 1, 0, 1, 0, 1, 0, 0;
  Eigen::HouseholderQR<Eigen::Matrix3d> qr((J * M).transpose());
  const Eigen::Matrix3d Rq = qr.matrixQR().triangularView<Eigen::Upper>();
  const Eigen::Matrix3d Q = qr.householderQ();
  Eigen::Matrix3d Kr = J * Rq.transpose() * J;
  Eigen::Matrix3d R = J * Q.transpose();
  // Positive diagonal of K: K D, D R with D = diag(sign(K_ii)) (D^2 = I).
  const Eigen::Vector3d signs(Kr(0, 0) < 0 ? -1 : 1, Kr(1, 1) < 0 ? -1 : 1, Kr(2, 2) < 0 ? -1 : 1);
  Kr = Kr * signs.asDiagonal();
  R = signs.asDiagonal() * R;
  // det M > 0 and diag K > 0 imply det R = +1.
  const Eigen::Vector3d t = Kr.triangularView<Eigen::Upper>().solve(P.col(3));
  *K = Kr / Kr(2, 2);
  *cam_from_world = Rigid3d(Eigen::Quaterniond(R).normalized(), t);
  return cam_from_world->AllFinite() && AllFinite(*K);
}

}  // namespace mvg
