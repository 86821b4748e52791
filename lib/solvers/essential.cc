#include "lib/solvers/essential.h"

#include <Eigen/SVD>

#include "lib/geometry/rotation.h"
#include "lib/solvers/linear_internal.h"

namespace mvg {

using solvers_internal::AllFinite;

int EssentialMatrix8Point(const std::vector<Eigen::Vector3d>& rays1,
                          const std::vector<Eigen::Vector3d>& rays2,
                          std::vector<Eigen::Matrix3d>* Es) {
  Es->clear();
  const size_t n = rays1.size();
  if (n < 8 || rays2.size() != n) return 0;
  Eigen::Matrix<double, 9, 1> e;
  auto row = [&](size_t i) {
    const Eigen::Vector3d x1 = rays1[i].normalized(), x2 = rays2[i].normalized();
    Eigen::Matrix<double, 9, 1> r;
    r << x2(0) * x1(0), x2(0) * x1(1), x2(0) * x1(2), x2(1) * x1(0), x2(1) * x1(1),
        x2(1) * x1(2), x2(2) * x1(0), x2(2) * x1(1), x2(2) * x1(2);
    return r;
  };
  if (n == 8) {
    Eigen::Matrix<double, 9, 8> At;
    for (size_t i = 0; i < 8; ++i) At.col(i) = row(i);
    if (!solvers_internal::NullSpaceOfTransposed<9, 8>(At, &e)) return 0;
  } else {
    solvers_internal::RowQR<9> qr;
    for (size_t i = 0; i < n; ++i) qr.AddRow(row(i).transpose());
    if (!qr.NullVector(&e)) return 0;
  }
  Eigen::Matrix3d M;
  M << e(0), e(1), e(2), e(3), e(4), e(5), e(6), e(7), e(8);
  const Eigen::Matrix3d E = ProjectToEssential(M);
  if (!AllFinite(E)) return 0;
  Es->push_back(E);
  return 1;
}

Eigen::Matrix3d EssentialFromRelativePose(const Rigid3d& cam2_from_cam1) {
  return CrossMatrix(cam2_from_cam1.translation) * cam2_from_cam1.rotation.toRotationMatrix();
}

Eigen::Matrix3d ProjectToEssential(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * Eigen::Vector3d(1, 1, 0).asDiagonal() * svd.matrixV().transpose();
}

int DecomposeEssentialMatrix(const Eigen::Matrix3d& E, std::array<Rigid3d, 4>* cam2_from_cam1) {
  if (!AllFinite(E)) return 0;
  // Closed form (Horn, "Recovering baseline and orientation from essential
  // matrix", JOSA A 1990) when E is essential to rounding, as the solvers'
  // outputs are: scaled so that |t| = 1 (|E|_F^2 = 2), E = [t]x R gives
  // cof(E) = t t^T R, whose columns (the cross products of E's columns) are
  // all parallel to t, and the twisted pair R = cof(E) -/+ [t]x E. A JacobiSVD
  // (the general path below) was 4x the cost.
  const double norm2 = E.squaredNorm();
  if (norm2 > 0 && std::isfinite(norm2)) {
    const Eigen::Matrix3d En = E * std::sqrt(2.0 / norm2);
    // 2 E E^T E - tr(E E^T) E = 0 for an essential matrix; tr = 2 here.
    if ((En * En.transpose() * En - En).squaredNorm() < 1e-22) {
      Eigen::Matrix3d cof;
      cof.col(0) = En.col(1).cross(En.col(2));
      cof.col(1) = En.col(2).cross(En.col(0));
      cof.col(2) = En.col(0).cross(En.col(1));
      int k = 0;
      for (int c = 1; c < 3; ++c) {
        if (cof.col(c).squaredNorm() > cof.col(k).squaredNorm()) k = c;
      }
      const Eigen::Vector3d t = cof.col(k).normalized();
      Eigen::Matrix3d tE;  // [t]x E, column by column
      for (int c = 0; c < 3; ++c) tE.col(c) = t.cross(En.col(c));
      const Eigen::Quaterniond q1 = Eigen::Quaterniond(Eigen::Matrix3d(cof - tE)).normalized();
      const Eigen::Quaterniond q2 = Eigen::Quaterniond(Eigen::Matrix3d(cof + tE)).normalized();
      (*cam2_from_cam1)[0] = Rigid3d(q1, t);
      (*cam2_from_cam1)[1] = Rigid3d(q1, -t);
      (*cam2_from_cam1)[2] = Rigid3d(q2, t);
      (*cam2_from_cam1)[3] = Rigid3d(q2, -t);
      return 4;
    }
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  if (!(s(0) > 0) || s(1) < 0.9 * s(0)) return 0;
  Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  // E is defined up to sign, so flipping U or V keeps it an essential
  // matrix; this makes U W V^T a rotation.
  if (U.determinant() < 0) U = -U;
  if (V.determinant() < 0) V = -V;
  Eigen::Matrix3d W;
  W << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const Eigen::Matrix3d R1 = U * W * V.transpose();
  const Eigen::Matrix3d R2 = U * W.transpose() * V.transpose();
  const Eigen::Vector3d t = U.col(2);
  (*cam2_from_cam1)[0] = Rigid3d(Eigen::Quaterniond(R1).normalized(), t);
  (*cam2_from_cam1)[1] = Rigid3d(Eigen::Quaterniond(R1).normalized(), -t);
  (*cam2_from_cam1)[2] = Rigid3d(Eigen::Quaterniond(R2).normalized(), t);
  (*cam2_from_cam1)[3] = Rigid3d(Eigen::Quaterniond(R2).normalized(), -t);
  return 4;
}

namespace {

// Depths (lambda1, lambda2) of the midpoint triangulation of
// lambda1 R x1 + t ~ lambda2 x2. False for (nearly) parallel rays.
inline bool MidpointDepths(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                           const Eigen::Vector3d& x1, const Eigen::Vector3d& x2, double* lambda1,
                           double* lambda2) {
  const Eigen::Vector3d a = R * x1;
  const double aa = a.squaredNorm(), bb = x2.squaredNorm(), ab = a.dot(x2);
  const double det = aa * bb - ab * ab;
  if (!(det > 1e-14 * aa * bb)) return false;
  const double at = a.dot(t), bt = x2.dot(t);
  *lambda1 = (-bb * at + ab * bt) / det;
  *lambda2 = (ab * -at + aa * bt) / det;
  return std::isfinite(*lambda1) && std::isfinite(*lambda2);
}

}  // namespace

int RelativePoseFromEssential(const Eigen::Matrix3d& E, const std::vector<Eigen::Vector3d>& rays1,
                              const std::vector<Eigen::Vector3d>& rays2,
                              Rigid3d* cam2_from_cam1, std::vector<char>* in_front) {
  if (rays1.size() != rays2.size()) return 0;
  std::array<Rigid3d, 4> candidates;
  if (DecomposeEssentialMatrix(E, &candidates) != 4) {
    if (in_front) in_front->assign(rays1.size(), 0);
    return 0;
  }
  int best = -1, best_count = 0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Matrix3d R = candidates[k].rotation.toRotationMatrix();
    const Eigen::Vector3d& t = candidates[k].translation;
    int count = 0;
    for (size_t i = 0; i < rays1.size(); ++i) {
      double l1, l2;
      if (MidpointDepths(R, t, rays1[i], rays2[i], &l1, &l2) && l1 > 0 && l2 > 0) ++count;
    }
    if (count > best_count) {
      best_count = count;
      best = k;
    }
  }
  if (in_front) in_front->assign(rays1.size(), 0);
  if (best < 0) return 0;
  *cam2_from_cam1 = candidates[best];
  if (in_front) {
    const Eigen::Matrix3d R = candidates[best].rotation.toRotationMatrix();
    for (size_t i = 0; i < rays1.size(); ++i) {
      double l1, l2;
      (*in_front)[i] = MidpointDepths(R, candidates[best].translation, rays1[i], rays2[i], &l1, &l2) &&
                       l1 > 0 && l2 > 0;
    }
  }
  return best_count;
}

}  // namespace mvg
