#include "lib/solvers/calibration.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "lib/geometry/rotation.h"
#include "lib/solvers/homography.h"
#include "lib/solvers/linear_internal.h"

namespace mvg {

using solvers_internal::AllFinite;

namespace {

// v_ij of Zhang's appendix B: h_i^T B h_j = v_ij^T b, b = [B11 B12 B22 B13 B23 B33].
Eigen::Matrix<double, 1, 6> V(const Eigen::Matrix3d& H, int i, int j) {
  const Eigen::Vector3d hi = H.col(i), hj = H.col(j);
  Eigen::Matrix<double, 1, 6> v;
  v << hi(0) * hj(0), hi(0) * hj(1) + hi(1) * hj(0), hi(1) * hj(1), hi(2) * hj(0) + hi(0) * hj(2),
      hi(2) * hj(1) + hi(1) * hj(2), hi(2) * hj(2);
  return v;
}

}  // namespace

bool CalibrateZhang(const std::vector<std::vector<Eigen::Vector2d>>& points2D_px_per_view,
                    const std::vector<std::vector<Eigen::Vector2d>>& target_points_xy_per_view,
                    Eigen::Matrix3d* K, std::vector<Rigid3d>* cams_from_target, bool zero_skew) {
  const size_t num_views = points2D_px_per_view.size();
  if (target_points_xy_per_view.size() != num_views) return false;
  if (num_views < 2 || (num_views == 2 && !zero_skew)) return false;
  // Upper-triangular similarity T of all image points, so that K' = T K is
  // upper triangular too and B' is well conditioned.
  std::vector<Eigen::Vector2d> all_points;
  for (size_t v = 0; v < num_views; ++v) {
    if (points2D_px_per_view[v].size() != target_points_xy_per_view[v].size() ||
        points2D_px_per_view[v].size() < 4) {
      return false;
    }
    all_points.insert(all_points.end(), points2D_px_per_view[v].begin(), points2D_px_per_view[v].end());
  }
  Eigen::Matrix3d T;
  if (!solvers_internal::HartleyNormalization(all_points, &T)) return false;

  std::vector<Eigen::Matrix3d> homographies(num_views);  // target -> normalized pixels
  std::vector<Eigen::Matrix3d> Hs;
  std::vector<Eigen::Vector2d> normalized;
  for (size_t v = 0; v < num_views; ++v) {
    normalized.clear();
    for (const auto& p : points2D_px_per_view[v]) normalized.push_back((T * p.homogeneous()).hnormalized());
    if (Homography4Point(target_points_xy_per_view[v], normalized, &Hs) != 1) return false;
    homographies[v] = Hs[0];
  }

  // V b = 0; with zero skew, B12 = 0 is imposed exactly by dropping it.
  Eigen::Matrix<double, 6, 1> b;
  if (zero_skew) {
    solvers_internal::RowQR<5> qr;
    for (const auto& H : homographies) {
      const Eigen::Matrix<double, 1, 6> r1 = V(H, 0, 1), r2 = V(H, 0, 0) - V(H, 1, 1);
      qr.AddRow((Eigen::Matrix<double, 1, 5>() << r1(0), r1(2), r1(3), r1(4), r1(5)).finished());
      qr.AddRow((Eigen::Matrix<double, 1, 5>() << r2(0), r2(2), r2(3), r2(4), r2(5)).finished());
    }
    Eigen::Matrix<double, 5, 1> b5;
    if (!qr.NullVector(&b5)) return false;
    b << b5(0), 0, b5(1), b5(2), b5(3), b5(4);
  } else {
    solvers_internal::RowQR<6> qr;
    for (const auto& H : homographies) {
      qr.AddRow(V(H, 0, 1));
      qr.AddRow(V(H, 0, 0) - V(H, 1, 1));
    }
    if (!qr.NullVector(&b)) return false;
  }
  Eigen::Matrix3d B;
  B << b(0), b(1), b(3), b(1), b(2), b(4), b(3), b(4), b(5);
  if (B(0, 0) < 0) B = -B;
  // B = K'^-T K'^-1 = L L^T with L^T = c K'^-1 upper triangular.
  Eigen::LLT<Eigen::Matrix3d> llt(B);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::Matrix3d Lt = llt.matrixU();
  Eigen::Matrix3d Kn = Lt.triangularView<Eigen::Upper>().solve(Eigen::Matrix3d::Identity());
  if (!AllFinite(Kn) || !(std::abs(Kn(2, 2)) > 0)) return false;
  Kn /= Kn(2, 2);
  Eigen::Matrix3d K_px = T.inverse() * Kn;
  K_px /= K_px(2, 2);
  if (zero_skew) K_px(0, 1) = 0;
  if (!AllFinite(K_px) || !(K_px(0, 0) > 0) || !(K_px(1, 1) > 0)) return false;

  // Extrinsics from H_px = T^-1 H_n ~ K [r1 r2 t].
  const Eigen::Matrix3d K_inv = K_px.inverse();
  const Eigen::Matrix3d T_inv = T.inverse();
  cams_from_target->clear();
  for (const auto& Hn : homographies) {
    const Eigen::Matrix3d A = K_inv * T_inv * Hn;
    double lambda = 1.0 / A.col(0).norm();
    if (A(2, 2) * lambda < 0) lambda = -lambda;  // t_z > 0
    const Eigen::Vector3d r1 = lambda * A.col(0), r2 = lambda * A.col(1), t = lambda * A.col(2);
    Eigen::Matrix3d R;
    R << r1, r2, r1.cross(r2);
    const Eigen::Matrix3d Rn = ProjectToRotation(R);
    Rigid3d cam_from_target(Eigen::Quaterniond(Rn).normalized(), t);
    if (!cam_from_target.AllFinite()) return false;
    cams_from_target->push_back(cam_from_target);
  }
  *K = K_px;
  return true;
}

}  // namespace mvg
