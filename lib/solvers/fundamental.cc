#include "lib/solvers/fundamental.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "lib/solvers/linear_internal.h"

namespace mvg {

using solvers_internal::AllFinite;
using solvers_internal::HartleyNormalization;

namespace {

// Row of the epipolar system for f = F in row-major order: x2^T F x1.
inline Eigen::Matrix<double, 1, 9> EpipolarRow(const Eigen::Vector3d& x1, const Eigen::Vector3d& x2) {
  Eigen::Matrix<double, 1, 9> row;
  row << x2(0) * x1(0), x2(0) * x1(1), x2(0) * x1(2), x2(1) * x1(0), x2(1) * x1(1),
      x2(1) * x1(2), x2(2) * x1(0), x2(2) * x1(1), x2(2) * x1(2);
  return row;
}

inline Eigen::Matrix3d FromRowMajor(const Eigen::Matrix<double, 9, 1>& f) {
  Eigen::Matrix3d F;
  F << f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7), f(8);
  return F;
}

// The nearest rank-2 matrix (Frobenius): with F = sum s_i u_i v_i^T,
// F - (F v3) v3^T drops the smallest term, so only v3 is needed, the
// eigenvector of F^T F with the smallest eigenvalue (closed-form symmetric
// 3x3 solve; a full JacobiSVD was half of the 8-point solver).
Eigen::Matrix3d EnforceRank2(const Eigen::Matrix3d& F) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(F.transpose() * F);
  const Eigen::Vector3d v3 = eig.eigenvectors().col(0);
  if (eig.info() == Eigen::Success && AllFinite(v3)) return F - (F * v3) * v3.transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d s = svd.singularValues();
  s(2) = 0;
  return svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
}

bool NormalizeFrobenius(Eigen::Matrix3d* F) {
  const double n = F->norm();
  if (!(n > 0) || !std::isfinite(n)) return false;
  *F /= n;
  return true;
}

}  // namespace

int FundamentalMatrix8Point(const std::vector<Eigen::Vector2d>& points1,
                            const std::vector<Eigen::Vector2d>& points2,
                            std::vector<Eigen::Matrix3d>* Fs) {
  Fs->clear();
  const size_t n = points1.size();
  if (n < 8 || points2.size() != n) return 0;
  Eigen::Matrix3d T1, T2;
  if (!HartleyNormalization(points1, &T1) || !HartleyNormalization(points2, &T2)) return 0;
  Eigen::Matrix<double, 9, 1> f;
  if (n == 8) {
    // Minimal case: the null vector of the 8 x 9 system from QR of its
    // transpose is cheaper than an SVD and as accurate.
    Eigen::Matrix<double, 9, 8> At;
    for (size_t i = 0; i < 8; ++i) {
      At.col(i) = EpipolarRow(T1 * points1[i].homogeneous(), T2 * points2[i].homogeneous()).transpose();
    }
    Eigen::Matrix<double, 9, 1> basis;
    if (!solvers_internal::NullSpaceOfTransposed<9, 8>(At, &basis)) return 0;
    f = basis;
  } else {
    solvers_internal::RowQR<9> qr;
    for (size_t i = 0; i < n; ++i) {
      qr.AddRow(EpipolarRow(T1 * points1[i].homogeneous(), T2 * points2[i].homogeneous()));
    }
    if (!qr.NullVector(&f)) return 0;
  }
  Eigen::Matrix3d F = T2.transpose() * EnforceRank2(FromRowMajor(f)) * T1;
  if (!NormalizeFrobenius(&F) || !AllFinite(F)) return 0;
  Fs->push_back(F);
  return 1;
}

int FundamentalMatrix7Point(const std::vector<Eigen::Vector2d>& points1,
                            const std::vector<Eigen::Vector2d>& points2,
                            std::vector<Eigen::Matrix3d>* Fs) {
  Fs->clear();
  if (points1.size() != 7 || points2.size() != 7) return 0;
  Eigen::Matrix3d T1, T2;
  if (!HartleyNormalization(points1, &T1) || !HartleyNormalization(points2, &T2)) return 0;
  Eigen::Matrix<double, 9, 7> At;
  for (int i = 0; i < 7; ++i) {
    At.col(i) = EpipolarRow(T1 * points1[i].homogeneous(), T2 * points2[i].homogeneous()).transpose();
  }
  Eigen::Matrix<double, 9, 2> basis;
  if (!solvers_internal::NullSpaceOfTransposed<9, 7>(At, &basis)) return 0;
  const Eigen::Matrix3d F1 = FromRowMajor(basis.col(0));
  const Eigen::Matrix3d F2 = FromRowMajor(basis.col(1));
  // det(F1 + a F2) = c0 + c1 a + c2 a^2 + c3 a^3, by exact interpolation.
  const double d0 = F1.determinant(), d1 = (F1 + F2).determinant(),
               dm1 = (F1 - F2).determinant(), c3 = F2.determinant();
  const double c0 = d0, c2 = 0.5 * (d1 + dm1) - d0, c1 = 0.5 * (d1 - dm1) - c3;
  // Solve in the better-conditioned of a or 1/a: F = F1 + a F2 or a' F1 + F2.
  const bool reversed = std::abs(c3) < std::abs(c0);
  double roots[3];
  const int num_roots = reversed ? solvers_internal::SolveCubicReal(c0, c1, c2, c3, roots)
                                 : solvers_internal::SolveCubicReal(c3, c2, c1, c0, roots);
  for (int i = 0; i < num_roots; ++i) {
    const Eigen::Matrix3d Fn = reversed ? Eigen::Matrix3d(roots[i] * F1 + F2)
                                        : Eigen::Matrix3d(F1 + roots[i] * F2);
    Eigen::Matrix3d F = T2.transpose() * Fn * T1;
    if (!NormalizeFrobenius(&F) || !AllFinite(F)) continue;
    Fs->push_back(F);
  }
  return static_cast<int>(Fs->size());
}

Eigen::Matrix3d FundamentalFromEssential(const Eigen::Matrix3d& E, const Eigen::Matrix3d& K1,
                                         const Eigen::Matrix3d& K2) {
  Eigen::Matrix3d F = K2.inverse().transpose() * E * K1.inverse();
  NormalizeFrobenius(&F);
  return F;
}

Eigen::Matrix3d EssentialFromFundamental(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K1,
                                         const Eigen::Matrix3d& K2) {
  Eigen::Matrix3d E = K2.transpose() * F * K1;
  NormalizeFrobenius(&E);
  return E;
}

}  // namespace mvg
