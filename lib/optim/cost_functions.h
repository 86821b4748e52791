// Ceres cost functors shared by the refiners (and by bundle adjustment when
// it lands in this layer). Each states its residual and parameter-block
// layout. Rotations are Eigen quaternions in Eigen's memory order
// (x, y, z, w), so Rigid3d::rotation.coeffs().data() is the parameter block
// and ceres::EigenQuaternionManifold is its manifold.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <type_traits>

#include "lib/camera/camera.h"
#include "lib/camera/models.h"
#include "lib/geometry/rigid3d.h"

namespace mvg {

namespace camera_internal {
template <typename Derived, int kNumFocal>
std::true_type DerivesFromPerspectiveModel(const PerspectiveModel<Derived, kNumFocal>*);
std::false_type DerivesFromPerspectiveModel(const void*);
}  // namespace camera_internal

// Whether a camera model is one of the perspective models (x = f (n + d(n))
// + c, n = (u / w, v / w): built on camera_internal::PerspectiveModel, every
// model but the fisheye). Such a model divides by the depth, so projecting
// (u, v, w) with w < 0 as (-u, -v, -w) gives the same u/w, v/w, the mirrored
// projection BAL's and COLMAP's bundle adjusters use; and ProjectionJacobians
// chains its Jacobians by hand around the distortion.
template <typename CameraModel>
constexpr bool IsPerspectiveModel() {
  return decltype(camera_internal::DerivesFromPerspectiveModel(static_cast<const CameraModel*>(nullptr)))::value;
}

// Pixel reprojection error of a world point through cam_from_world and a
// camera model: r = ImgFromCam(params, R X + t) - xy_observed (2 residuals).
// Parameter blocks: [0] cam_from_world rotation (4, x y z w), [1]
// cam_from_world translation (3), [2] point3D_in_world (3), [3] camera
// params (CameraModel::kNumParams, COLMAP order). Points that cannot be
// projected (behind the camera) make the evaluation fail, so Ceres rejects
// the step. With kMirrorBehind a perspective model instead divides by the
// depth whatever its sign (bundle adjustment: a point behind its camera has
// a smooth residual, as in BAL); only w == 0 (and the fisheye's rear pole)
// fails.
template <typename CameraModel, bool kMirrorBehind = false>
struct ReprojectionErrorCost {
  explicit ReprojectionErrorCost(const Eigen::Vector2d& xy) : xy_(xy) {}

  template <typename T>
  bool operator()(const T* rotation, const T* translation, const T* point3D, const T* params,
                  T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(rotation);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(translation);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> X(point3D);
    Eigen::Matrix<T, 3, 1> p = q * X + t;
    if (kMirrorBehind && IsPerspectiveModel<CameraModel>() && p[2] < T(0)) p = -p;
    T x, y;
    if (!CameraModel::ImgFromCam(params, p[0], p[1], p[2], &x, &y)) return false;
    residuals[0] = x - T(xy_.x());
    residuals[1] = y - T(xy_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& xy) {
    return new ceres::AutoDiffCostFunction<ReprojectionErrorCost, 2, 4, 3, 3,
                                           CameraModel::kNumParams>(
        new ReprojectionErrorCost(xy));
  }

 private:
  Eigen::Vector2d xy_;
};

// ReprojectionErrorCost for a runtime model id; throws std::invalid_argument
// for an unknown model.
ceres::CostFunction* CreateReprojectionErrorCost(CameraModelId model_id, const Eigen::Vector2d& xy);

// Sampson error of the epipolar constraint x2^T E x1 = 0 on the normalized
// image plane, E = [t]_x R for cam2_from_cam1 = (R, t):
// r = x2^T E x1 / sqrt((E x1)_1^2 + (E x1)_2^2 + (E^T x2)_1^2 + (E^T x2)_2^2)
// with x_i = [p_i, 1] (1 residual, in normalized units).
// Parameter blocks: [0] cam2_from_cam1 rotation (4, x y z w), [1] its
// translation direction (3, on ceres::SphereManifold<3>: |t| = 1 is the gauge).
struct SampsonEssentialCost {
  SampsonEssentialCost(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) : p1_(p1), p2_(p2) {}

  template <typename T>
  bool operator()(const T* rotation, const T* translation, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(rotation);
    const Eigen::Matrix<T, 3, 3> R = q.toRotationMatrix();
    Eigen::Matrix<T, 3, 3> tx;
    tx << T(0), -translation[2], translation[1], translation[2], T(0), -translation[0],
        -translation[1], translation[0], T(0);
    const Eigen::Matrix<T, 3, 3> E = tx * R;
    const Eigen::Matrix<T, 3, 1> x1(T(p1_.x()), T(p1_.y()), T(1));
    const Eigen::Matrix<T, 3, 1> x2(T(p2_.x()), T(p2_.y()), T(1));
    residual[0] = SampsonResidual(E, x1, x2);
    return true;
  }

  template <typename T>
  static T SampsonResidual(const Eigen::Matrix<T, 3, 3>& M, const Eigen::Matrix<T, 3, 1>& x1,
                           const Eigen::Matrix<T, 3, 1>& x2) {
    const Eigen::Matrix<T, 3, 1> Mx1 = M * x1;
    const Eigen::Matrix<T, 3, 1> Mtx2 = M.transpose() * x2;
    const T denom = Mx1[0] * Mx1[0] + Mx1[1] * Mx1[1] + Mtx2[0] * Mtx2[0] + Mtx2[1] * Mtx2[1];
    // sqrt of 0 has no derivative; a zero denominator means a zero numerator.
    if (camera_internal::ScalarOf(denom) <= 0) return T(0);
    return x2.dot(Mx1) / sqrt(denom);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) {
    return new ceres::AutoDiffCostFunction<SampsonEssentialCost, 1, 4, 3>(
        new SampsonEssentialCost(p1, p2));
  }

 private:
  Eigen::Vector2d p1_, p2_;
};

// Sampson error (pixels) of x2^T F x1 = 0 with F on the rank-2 manifold:
// F = U diag(1, s, 0) V^T, U and V rotations.
// Parameter blocks: [0] U (4, quaternion x y z w), [1] V (4, quaternion),
// [2] s (1). (Bartoli & Sturm, "Nonlinear estimation of the fundamental
// matrix with minimal parameters", PAMI 2004, orthonormal representation.)
struct SampsonFundamentalCost {
  SampsonFundamentalCost(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) : p1_(p1), p2_(p2) {}

  template <typename T>
  static Eigen::Matrix<T, 3, 3> F(const T* u, const T* v, const T* s) {
    const Eigen::Matrix<T, 3, 3> U = Eigen::Map<const Eigen::Quaternion<T>>(u).toRotationMatrix();
    const Eigen::Matrix<T, 3, 3> V = Eigen::Map<const Eigen::Quaternion<T>>(v).toRotationMatrix();
    return U.col(0) * V.col(0).transpose() + s[0] * U.col(1) * V.col(1).transpose();
  }

  template <typename T>
  bool operator()(const T* u, const T* v, const T* s, T* residual) const {
    const Eigen::Matrix<T, 3, 1> x1(T(p1_.x()), T(p1_.y()), T(1));
    const Eigen::Matrix<T, 3, 1> x2(T(p2_.x()), T(p2_.y()), T(1));
    residual[0] = SampsonEssentialCost::SampsonResidual<T>(F(u, v, s), x1, x2);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) {
    return new ceres::AutoDiffCostFunction<SampsonFundamentalCost, 1, 4, 4, 1>(
        new SampsonFundamentalCost(p1, p2));
  }

 private:
  Eigen::Vector2d p1_, p2_;
};

// Transfer error x2 - dehomog(H x1) in image 2 (2 residuals, the input's
// units). Parameter block: [0] H (9, column-major as Eigen::Matrix3d stores
// it, on ceres::SphereManifold<9>: the projective scale is the gauge).
struct HomographyTransferCost {
  HomographyTransferCost(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) : p1_(p1), p2_(p2) {}

  template <typename T>
  bool operator()(const T* h, T* residuals) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 3>> H(h);
    const Eigen::Matrix<T, 3, 1> x2 = H * Eigen::Matrix<T, 3, 1>(T(p1_.x()), T(p1_.y()), T(1));
    if (camera_internal::ScalarOf(x2[2]) == 0) return false;
    residuals[0] = x2[0] / x2[2] - T(p2_.x());
    residuals[1] = x2[1] / x2[2] - T(p2_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) {
    return new ceres::AutoDiffCostFunction<HomographyTransferCost, 2, 9>(
        new HomographyTransferCost(p1, p2));
  }

 private:
  Eigen::Vector2d p1_, p2_;
};

// ReprojectionErrorCost with the point and the camera held constant (so the
// Jets carry the 7 pose parameters only): absolute pose refinement.
// Parameter blocks: [0] cam_from_world rotation (4, x y z w), [1] translation (3).
template <typename CameraModel>
struct PoseReprojectionErrorCost {
  PoseReprojectionErrorCost(const Eigen::Vector2d& xy, const Eigen::Vector3d& point3D, const double* params)
      : xy_(xy), point3D_(point3D) {
    std::copy(params, params + CameraModel::kNumParams, params_);
  }

  template <typename T>
  bool operator()(const T* rotation, const T* translation, T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(rotation);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(translation);
    const Eigen::Matrix<T, 3, 1> p = q * point3D_.cast<T>() + t;
    T params[CameraModel::kNumParams];
    for (int k = 0; k < CameraModel::kNumParams; ++k) params[k] = T(params_[k]);
    T x, y;
    if (!CameraModel::ImgFromCam(params, p[0], p[1], p[2], &x, &y)) return false;
    residuals[0] = x - T(xy_.x());
    residuals[1] = y - T(xy_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& xy, const Eigen::Vector3d& point3D, const double* params) {
    return new ceres::AutoDiffCostFunction<PoseReprojectionErrorCost, 2, 4, 3>(
        new PoseReprojectionErrorCost(xy, point3D, params));
  }

 private:
  Eigen::Vector2d xy_;
  Eigen::Vector3d point3D_;
  double params_[CameraModel::kNumParams];
};

// ReprojectionErrorCost with the pose and the camera held constant:
// multi-view point refinement. Parameter block: [0] point3D_in_world (3).
template <typename CameraModel>
struct PointReprojectionErrorCost {
  PointReprojectionErrorCost(const Eigen::Vector2d& xy, const Eigen::Matrix3x4d& cam_from_world, const double* params)
      : xy_(xy), cam_from_world_(cam_from_world) {
    std::copy(params, params + CameraModel::kNumParams, params_);
  }

  template <typename T>
  bool operator()(const T* point3D, T* residuals) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> X(point3D);
    const Eigen::Matrix<T, 3, 1> p = cam_from_world_.leftCols<3>().cast<T>() * X + cam_from_world_.col(3).cast<T>();
    T params[CameraModel::kNumParams];
    for (int k = 0; k < CameraModel::kNumParams; ++k) params[k] = T(params_[k]);
    T x, y;
    if (!CameraModel::ImgFromCam(params, p[0], p[1], p[2], &x, &y)) return false;
    residuals[0] = x - T(xy_.x());
    residuals[1] = y - T(xy_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& xy, const Eigen::Matrix3x4d& cam_from_world,
                                     const double* params) {
    return new ceres::AutoDiffCostFunction<PointReprojectionErrorCost, 2, 3>(
        new PointReprojectionErrorCost(xy, cam_from_world, params));
  }

 private:
  Eigen::Vector2d xy_;
  Eigen::Matrix3x4d cam_from_world_;
  double params_[CameraModel::kNumParams];
};

// Derivatives dR/dq_k of R(q) = I + 2 w [v]_x + 2 [v]_x^2, v = (x, y, z)
// (the rotation of a unit quaternion as Eigen computes it, which is also what
// Eigen's q * X evaluates), k in Eigen's coefficient order x y z w.
inline void QuaternionRotationDerivatives(double x, double y, double z, double w, Eigen::Matrix3d dR[4]) {
  dR[0] << 0, 2 * y, 2 * z, 2 * y, -4 * x, -2 * w, 2 * z, 2 * w, -4 * x;
  dR[1] << -4 * y, 2 * x, 2 * w, 2 * x, 0, 2 * z, -2 * w, 2 * z, -4 * y;
  dR[2] << -4 * z, -2 * w, 2 * x, 2 * w, -4 * z, 2 * y, 2 * x, 2 * y, 0;
  dR[3] << 0, -2 * z, 2 * y, 2 * z, 0, -2 * x, -2 * y, 2 * x, 0;
}

// PoseReprojectionErrorCost with the pose derivatives in closed form (dp/dt
// = I, dp/dq_k = dR_k X) chained with the camera model's 2x3 projection
// Jacobian from 3-dimensional Jets; same residuals and blocks. Several times
// cheaper than 7-dimensional autodiff through the quaternion rotation; the
// tests compare the two.
template <typename CameraModel>
class PoseReprojectionAnalyticCost : public ceres::SizedCostFunction<2, 4, 3> {
 public:
  PoseReprojectionAnalyticCost(const Eigen::Vector2d& xy, const Eigen::Vector3d& point3D, const double* params)
      : xy_(xy), point3D_(point3D) {
    std::copy(params, params + CameraModel::kNumParams, params_);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const double* q = parameters[0];
    const Eigen::Map<const Eigen::Quaterniond> rotation(q);
    const Eigen::Map<const Eigen::Vector3d> t(parameters[1]);
    const Eigen::Vector3d p = rotation * point3D_ + t;
    if (jacobians == nullptr || (jacobians[0] == nullptr && jacobians[1] == nullptr)) {
      double x, y;
      if (!CameraModel::ImgFromCam(params_, p[0], p[1], p[2], &x, &y)) return false;
      residuals[0] = x - xy_.x();
      residuals[1] = y - xy_.y();
      return true;
    }
    using Jet3 = ceres::Jet<double, 3>;
    Jet3 params[CameraModel::kNumParams];
    for (int k = 0; k < CameraModel::kNumParams; ++k) params[k] = Jet3(params_[k]);
    Jet3 x, y;
    if (!CameraModel::ImgFromCam(params, Jet3(p[0], 0), Jet3(p[1], 1), Jet3(p[2], 2), &x, &y)) return false;
    residuals[0] = x.a - xy_.x();
    residuals[1] = y.a - xy_.y();
    Eigen::Matrix<double, 2, 3> J;
    J.row(0) = x.v.transpose();
    J.row(1) = y.v.transpose();
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> dt(jacobians[1]);
      dt = J;
    }
    if (jacobians[0] != nullptr) {
      Eigen::Matrix3d dR[4];
      QuaternionRotationDerivatives(q[0], q[1], q[2], q[3], dR);
      Eigen::Map<Eigen::Matrix<double, 2, 4, Eigen::RowMajor>> dq(jacobians[0]);
      for (int k = 0; k < 4; ++k) dq.col(k) = J * (dR[k] * point3D_);
    }
    return true;
  }

 private:
  Eigen::Vector2d xy_;
  Eigen::Vector3d point3D_;
  double params_[CameraModel::kNumParams];
};

// The Jacobians of ImgFromCam(params, p) with respect to the camera point p
// (2x3) and the params (2 x kNumParams); false where ImgFromCam fails. A
// perspective model (x = f (n + d(n)) + c, n = (u / w, v / w)) is chained by
// hand around its distortion d, which alone runs on Jets, of 2 + its number
// of distortion parameters (SIMPLE_RADIAL: 3 instead of 7); any other model
// runs ImgFromCam on Jets of 3 + kNumParams.
template <typename CameraModel>
bool ProjectionJacobians(const double* params, const Eigen::Vector3d& p, Eigen::Matrix<double, 2, 3>* dp,
                         Eigen::Matrix<double, 2, CameraModel::kNumParams, Eigen::RowMajor>* dparams) {
  constexpr int kN = CameraModel::kNumParams;
  if constexpr (IsPerspectiveModel<CameraModel>()) {
    constexpr int kF = CameraModel::kFocalCount;
    constexpr int kNumExtra = kN - kF - 2;
    if (!(p.z() > 0)) return false;
    using Jet = ceres::Jet<double, 2 + kNumExtra>;
    const double xn = p.x() / p.z(), yn = p.y() / p.z();
    Jet extra[kNumExtra > 0 ? kNumExtra : 1];
    for (int k = 0; k < kNumExtra; ++k) extra[k] = Jet(params[kF + 2 + k], 2 + k);
    Jet dx, dy;
    CameraModel::Distortion(extra, Jet(xn, 0), Jet(yn, 1), &dx, &dy);
    const double fx = params[0], fy = params[kF - 1];
    // d(x, y)/dn = diag(f) (I + dd/dn); dn/dp = [I / w, -n / w].
    Eigen::Matrix2d dn;
    dn << fx * (1 + dx.v[0]), fx * dx.v[1], fy * dy.v[0], fy * (1 + dy.v[1]);
    Eigen::Matrix<double, 2, 3> n_by_p;
    n_by_p << 1 / p.z(), 0, -xn / p.z(), 0, 1 / p.z(), -yn / p.z();
    *dp = dn * n_by_p;
    dparams->setZero();
    (*dparams)(0, 0) = xn + dx.a;
    (*dparams)(1, kF - 1) = yn + dy.a;
    (*dparams)(0, kF) = 1;
    (*dparams)(1, kF + 1) = 1;
    for (int k = 0; k < kNumExtra; ++k) {
      (*dparams)(0, kF + 2 + k) = fx * dx.v[2 + k];
      (*dparams)(1, kF + 2 + k) = fy * dy.v[2 + k];
    }
    return true;
  } else {
    using Jet = ceres::Jet<double, 3 + kN>;
    Jet jet_params[kN];
    for (int k = 0; k < kN; ++k) jet_params[k] = Jet(params[k], 3 + k);
    Jet x, y;
    if (!CameraModel::ImgFromCam(jet_params, Jet(p[0], 0), Jet(p[1], 1), Jet(p[2], 2), &x, &y)) return false;
    dp->row(0) = x.v.template head<3>().transpose();
    dp->row(1) = y.v.template head<3>().transpose();
    dparams->row(0) = x.v.template tail<kN>().transpose();
    dparams->row(1) = y.v.template tail<kN>().transpose();
    return true;
  }
}

// ReprojectionErrorCost<CameraModel, kMirrorBehind = true> (bundle
// adjustment) with the rigid part in closed form: p = R(q) X + t, dp/dt = I,
// dp/dX = R, dp/dq_k = dR_k X, negated where p is mirrored (p -> -p behind a
// perspective camera); only the projection runs on Jets (ProjectionJacobians:
// of a perspective model only its distortion). Writes the residual and
// each Jacobian block whose pointer is non-null (row-major, 2 rows): dq 2x4
// (x y z w), dt 2x3, dX 2x3, dc 2 x kNumParams. The tests compare it with
// autodiff; bench/bundle_bench.cc measures the difference.
template <typename CameraModel>
bool BundleReprojectionWithJacobians(const Eigen::Vector2d& xy, const double* q, const double* translation,
                                     const double* point3D, const double* params, double* residuals, double* dq,
                                     double* dt, double* dX, double* dc) {
  constexpr int kN = CameraModel::kNumParams;
  const Eigen::Matrix3d R = Eigen::Map<const Eigen::Quaterniond>(q).toRotationMatrix();
  const Eigen::Map<const Eigen::Vector3d> t(translation);
  const Eigen::Map<const Eigen::Vector3d> X(point3D);
  Eigen::Vector3d p = R * X + t;
  double sign = 1;
  if (IsPerspectiveModel<CameraModel>() && p.z() < 0) {
    p = -p;
    sign = -1;
  }
  if (dq == nullptr && dt == nullptr && dX == nullptr && dc == nullptr) {
    double x, y;
    if (!CameraModel::ImgFromCam(params, p[0], p[1], p[2], &x, &y)) return false;
    residuals[0] = x - xy.x();
    residuals[1] = y - xy.y();
    return true;
  }
  // d(residual)/dp and d(residual)/d(params).
  Eigen::Matrix<double, 2, 3> J;
  Eigen::Matrix<double, 2, kN, Eigen::RowMajor> camera_jacobian;
  if (!ProjectionJacobians<CameraModel>(params, p, &J, &camera_jacobian)) return false;
  // The residual in doubles, as without Jacobians: Jet arithmetic rounds
  // differently (a / b is a * (1 / b)), and Ceres compares costs of both kinds.
  double xd = 0, yd = 0;  // ImgFromCam succeeds: the Jacobians' call did.
  CameraModel::ImgFromCam(params, p[0], p[1], p[2], &xd, &yd);
  residuals[0] = xd - xy.x();
  residuals[1] = yd - xy.y();
  J *= sign;  // The mirror's sign folded in.
  using Matrix23 = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;
  if (dq != nullptr) {
    Eigen::Matrix3d dR[4];
    QuaternionRotationDerivatives(q[0], q[1], q[2], q[3], dR);
    Eigen::Map<Eigen::Matrix<double, 2, 4, Eigen::RowMajor>> dq_map(dq);
    for (int k = 0; k < 4; ++k) dq_map.col(k) = J * (dR[k] * X);
  }
  if (dt != nullptr) Eigen::Map<Matrix23>{dt} = J;
  if (dX != nullptr) Eigen::Map<Matrix23>{dX} = J * R;
  if (dc != nullptr) Eigen::Map<Eigen::Matrix<double, 2, kN, Eigen::RowMajor>>{dc} = camera_jacobian;
  return true;
}

// BundleReprojectionWithJacobians as a cost function. Parameter blocks: [0]
// rotation (4, x y z w), [1] translation (3), [2] point3D_in_world (3), [3]
// camera params; the same residuals as ReprojectionErrorCost<CameraModel, true>.
template <typename CameraModel>
class BundleReprojectionAnalyticCost
    : public ceres::SizedCostFunction<2, 4, 3, 3, CameraModel::kNumParams> {
 public:
  explicit BundleReprojectionAnalyticCost(const Eigen::Vector2d& xy) : xy_(xy) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    double* none[4] = {nullptr, nullptr, nullptr, nullptr};
    double** J = jacobians != nullptr ? jacobians : none;
    return BundleReprojectionWithJacobians<CameraModel>(xy_, parameters[0], parameters[1], parameters[2],
                                                        parameters[3], residuals, J[0], J[1], J[2], J[3]);
  }

 private:
  Eigen::Vector2d xy_;
};

// The same residual with the pose in one block: [0] the pose (rotation x y z
// w, then translation: 7), [1] point3D_in_world (3), [2] camera params.
// Bundle adjustment uses it when cameras are shared between images: with
// one f-block per pose instead of two, Ceres's Schur eliminator updates a
// quarter as many cells per pair of images of a track (each under a lock),
// and with a constant camera every f-block has 6 tangent dimensions, so it
// takes its fixed-size <2, 3, 6> path.
template <typename CameraModel>
class BundlePoseBlockAnalyticCost : public ceres::SizedCostFunction<2, 7, 3, CameraModel::kNumParams> {
 public:
  explicit BundlePoseBlockAnalyticCost(const Eigen::Vector2d& xy) : xy_(xy) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const double* pose = parameters[0];
    if (jacobians == nullptr) {
      return BundleReprojectionWithJacobians<CameraModel>(xy_, pose, pose + 4, parameters[1], parameters[2],
                                                          residuals, nullptr, nullptr, nullptr, nullptr);
    }
    double dq[8], dt[6];
    const bool pose_jacobian = jacobians[0] != nullptr;
    if (!BundleReprojectionWithJacobians<CameraModel>(xy_, pose, pose + 4, parameters[1], parameters[2], residuals,
                                                      pose_jacobian ? dq : nullptr, pose_jacobian ? dt : nullptr,
                                                      jacobians[1], jacobians[2])) {
      return false;
    }
    if (pose_jacobian) {
      for (int row = 0; row < 2; ++row) {
        std::copy_n(dq + 4 * row, 4, jacobians[0] + 7 * row);
        std::copy_n(dt + 3 * row, 3, jacobians[0] + 7 * row + 4);
      }
    }
    return true;
  }

 private:
  Eigen::Vector2d xy_;
};

// The same residual with one parameter block per image: [0] the image block
// (rotation x y z w, translation, then the camera params: 7 + kNumParams),
// [1] point3D_in_world (3). Bundle adjustment uses it when every camera
// belongs to one image (BAL problems, one camera per image): with a single
// f-block per image, Ceres's Schur eliminator updates one cell per pair of
// images of a track instead of nine, through its fixed-size <2, 3, 9> path.
template <typename CameraModel>
class BundleImageBlockAnalyticCost
    : public ceres::SizedCostFunction<2, 7 + CameraModel::kNumParams, 3> {
 public:
  static constexpr int kN = CameraModel::kNumParams;
  static constexpr int kBlockSize = 7 + kN;
  explicit BundleImageBlockAnalyticCost(const Eigen::Vector2d& xy) : xy_(xy) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const double* block = parameters[0];
    if (jacobians == nullptr || (jacobians[0] == nullptr && jacobians[1] == nullptr)) {
      return BundleReprojectionWithJacobians<CameraModel>(xy_, block, block + 4, parameters[1], block + 7, residuals,
                                                          nullptr, nullptr, nullptr, nullptr);
    }
    double dq[8], dt[6], dc[2 * kN];
    if (!BundleReprojectionWithJacobians<CameraModel>(xy_, block, block + 4, parameters[1], block + 7, residuals, dq,
                                                      dt, jacobians[1], dc)) {
      return false;
    }
    if (jacobians[0] != nullptr) {
      for (int row = 0; row < 2; ++row) {
        double* out = jacobians[0] + row * kBlockSize;
        std::copy_n(dq + 4 * row, 4, out);
        std::copy_n(dt + 3 * row, 3, out + 4);
        std::copy_n(dc + kN * row, kN, out + 7);
      }
    }
    return true;
  }

 private:
  Eigen::Vector2d xy_;
};

// Runtime-model factories; throw std::invalid_argument for an unknown model.
// The pose-only cost is PoseReprojectionAnalyticCost.
ceres::CostFunction* CreatePoseReprojectionErrorCost(const Camera& camera, const Eigen::Vector2d& xy,
                                                     const Eigen::Vector3d& point3D_in_world);
ceres::CostFunction* CreatePointReprojectionErrorCost(const Camera& camera, const Eigen::Vector2d& xy,
                                                      const Rigid3d& cam_from_world);

// SampsonEssentialCost with analytic derivatives (same residual, same
// parameter blocks): r = c / sqrt(d), c = x2^T E x1, d = (E x1)_1^2 +
// (E x1)_2^2 + (E^T x2)_1^2 + (E^T x2)_2^2, E = [t]_x R(q); dr/dE from the
// quotient rule, chained through dE/dq = [t]_x dR/dq (R of a unit
// quaternion, Eigen's x y z w order) and dE/dt_k = [e_k]_x R. About five
// times cheaper than autodiff; tests compare the two.
class SampsonEssentialAnalyticCost : public ceres::SizedCostFunction<1, 4, 3> {
 public:
  SampsonEssentialAnalyticCost(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2) : p1_(p1), p2_(p2) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector2d p1_, p2_;
};

}  // namespace mvg
