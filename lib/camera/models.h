// Camera models with COLMAP's ids, names and parameter order.
//
// Each model is a struct of static templated functions over `const T* params`
// so the same code runs on double and on ceres::Jet:
//
//   ImgFromCam(params, u, v, w, &x, &y): project the camera-frame point
//     (u, v, w) (x right, y down, z forward) to the pixel (x, y). Pixels use
//     COLMAP's convention: the image's top-left corner is (0, 0) and the
//     centre of the first pixel is (0.5, 0.5). Returns false when the point
//     cannot be projected (behind a perspective camera, at the fisheye's pole).
//   CamFromImg(params, x, y, &u, &v, &w): the ray through pixel (x, y):
//     (u, v, 1) whenever the ray points forward; for fisheye pixels beyond 90
//     degrees, a unit ray with w <= 0. Distortion is inverted iteratively.
//
// Perspective models distort normalized coordinates (xn, yn) = (u/w, v/w):
//   x = fx * (xn + dx) + cx,  y = fy * (yn + dy) + cy,
// with (dx, dy) = Distortion(extra params, xn, yn) as in COLMAP/OpenCV.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

namespace mvg {

enum class CameraModelId : int {
  kInvalid = -1,
  kSimplePinhole = 0,
  kPinhole = 1,
  kSimpleRadial = 2,
  kRadial = 3,
  kOpenCV = 4,
  kOpenCVFisheye = 5,
  kFullOpenCV = 6,
};

namespace camera_internal {

// The plain value of a double, a long double or a ceres::Jet (its .a), for
// stopping tests.
inline double ScalarOf(double x) { return x; }
inline double ScalarOf(long double x) { return static_cast<double>(x); }
template <typename T>
double ScalarOf(const T& x) {
  return x.a;
}

// Solves xn + d(xn) = xd for xn by Newton's method with a central-difference
// Jacobian (as COLMAP does). Converges wherever the distortion map is locally
// invertible, which for physical lenses is the whole image.
template <typename Model, typename T>
void IterativeUndistortion(const T* extra, T* u, T* v) {
  constexpr int kMaxIterations = 100;
  constexpr double kMaxStepNorm = 1e-12;
  constexpr double kRelStepSize = 1e-6;
  const T xd = *u, yd = *v;
  T x = xd, y = yd;
  for (int i = 0; i < kMaxIterations; ++i) {
    const double step0 =
        std::max(std::numeric_limits<double>::epsilon(), std::abs(kRelStepSize * ScalarOf(x)));
    const double step1 =
        std::max(std::numeric_limits<double>::epsilon(), std::abs(kRelStepSize * ScalarOf(y)));
    T dx, dy, dx0b, dy0b, dx0f, dy0f, dx1b, dy1b, dx1f, dy1f;
    Model::Distortion(extra, x, y, &dx, &dy);
    Model::Distortion(extra, x - T(step0), y, &dx0b, &dy0b);
    Model::Distortion(extra, x + T(step0), y, &dx0f, &dy0f);
    Model::Distortion(extra, x, y - T(step1), &dx1b, &dy1b);
    Model::Distortion(extra, x, y + T(step1), &dx1f, &dy1f);
    // J = I + d(distortion)/d(x, y).
    const T j00 = T(1) + (dx0f - dx0b) / T(2 * step0);
    const T j01 = (dx1f - dx1b) / T(2 * step1);
    const T j10 = (dy0f - dy0b) / T(2 * step0);
    const T j11 = T(1) + (dy1f - dy1b) / T(2 * step1);
    const T rx = x + dx - xd, ry = y + dy - yd;
    const T det = j00 * j11 - j01 * j10;
    if (ScalarOf(det) == 0.0) break;
    const T sx = (j11 * rx - j01 * ry) / det;
    const T sy = (-j10 * rx + j00 * ry) / det;
    x -= sx;
    y -= sy;
    const double step_norm2 = ScalarOf(sx) * ScalarOf(sx) + ScalarOf(sy) * ScalarOf(sy);
    if (!(step_norm2 > kMaxStepNorm * kMaxStepNorm * (1 + ScalarOf(x) * ScalarOf(x)))) break;
  }
  *u = x;
  *v = y;
}

// Shared code of the perspective models: focal layout (one f or fx, fy),
// principal point, and the distortion supplied by Derived.
template <typename Derived, int kNumFocal>
struct PerspectiveModel {
  static constexpr int kFocalCount = kNumFocal;
  static constexpr int kExtraIdx = kNumFocal + 2;

  template <typename T>
  static bool ImgFromCam(const T* params, T u, T v, T w, T* x, T* y) {
    using std::abs;
    if (!(w > T(0))) return false;
    const T xn = u / w, yn = v / w;
    T dx, dy;
    Derived::Distortion(params + kExtraIdx, xn, yn, &dx, &dy);
    const T& fx = params[0];
    const T& fy = params[kNumFocal - 1];
    *x = fx * (xn + dx) + params[kNumFocal];
    *y = fy * (yn + dy) + params[kNumFocal + 1];
    return true;
  }

  template <typename T>
  static bool CamFromImg(const T* params, T x, T y, T* u, T* v, T* w) {
    const T& fx = params[0];
    const T& fy = params[kNumFocal - 1];
    *u = (x - params[kNumFocal]) / fx;
    *v = (y - params[kNumFocal + 1]) / fy;
    if (Derived::kNumParams > kExtraIdx) {
      IterativeUndistortion<Derived>(params + kExtraIdx, u, v);
    }
    *w = T(1);
    return true;
  }
};

}  // namespace camera_internal

struct SimplePinholeModel
    : camera_internal::PerspectiveModel<SimplePinholeModel, 1> {
  static constexpr CameraModelId kModelId = CameraModelId::kSimplePinhole;
  static constexpr const char* kName = "SIMPLE_PINHOLE";
  static constexpr int kNumParams = 3;
  static constexpr const char* kParamsInfo = "f, cx, cy";
  template <typename T>
  static void Distortion(const T*, T, T, T* du, T* dv) {
    *du = T(0);
    *dv = T(0);
  }
};

struct PinholeModel : camera_internal::PerspectiveModel<PinholeModel, 2> {
  static constexpr CameraModelId kModelId = CameraModelId::kPinhole;
  static constexpr const char* kName = "PINHOLE";
  static constexpr int kNumParams = 4;
  static constexpr const char* kParamsInfo = "fx, fy, cx, cy";
  template <typename T>
  static void Distortion(const T*, T, T, T* du, T* dv) {
    *du = T(0);
    *dv = T(0);
  }
};

// d = k r^2 (xn, yn).
struct SimpleRadialModel : camera_internal::PerspectiveModel<SimpleRadialModel, 1> {
  static constexpr CameraModelId kModelId = CameraModelId::kSimpleRadial;
  static constexpr const char* kName = "SIMPLE_RADIAL";
  static constexpr int kNumParams = 4;
  static constexpr const char* kParamsInfo = "f, cx, cy, k";
  template <typename T>
  static void Distortion(const T* extra, T u, T v, T* du, T* dv) {
    const T radial = extra[0] * (u * u + v * v);
    *du = u * radial;
    *dv = v * radial;
  }
};

// d = (k1 r^2 + k2 r^4) (xn, yn).
struct RadialModel : camera_internal::PerspectiveModel<RadialModel, 1> {
  static constexpr CameraModelId kModelId = CameraModelId::kRadial;
  static constexpr const char* kName = "RADIAL";
  static constexpr int kNumParams = 5;
  static constexpr const char* kParamsInfo = "f, cx, cy, k1, k2";
  template <typename T>
  static void Distortion(const T* extra, T u, T v, T* du, T* dv) {
    const T r2 = u * u + v * v;
    const T radial = extra[0] * r2 + extra[1] * r2 * r2;
    *du = u * radial;
    *dv = v * radial;
  }
};

// OpenCV's model with two radial and two tangential terms:
// d = (k1 r^2 + k2 r^4) p + (2 p1 xy + p2 (r^2 + 2x^2), 2 p2 xy + p1 (r^2 + 2y^2)).
struct OpenCVModel : camera_internal::PerspectiveModel<OpenCVModel, 2> {
  static constexpr CameraModelId kModelId = CameraModelId::kOpenCV;
  static constexpr const char* kName = "OPENCV";
  static constexpr int kNumParams = 8;
  static constexpr const char* kParamsInfo = "fx, fy, cx, cy, k1, k2, p1, p2";
  template <typename T>
  static void Distortion(const T* extra, T u, T v, T* du, T* dv) {
    const T &k1 = extra[0], &k2 = extra[1], &p1 = extra[2], &p2 = extra[3];
    const T u2 = u * u, uv = u * v, v2 = v * v, r2 = u2 + v2;
    const T radial = k1 * r2 + k2 * r2 * r2;
    *du = u * radial + T(2) * p1 * uv + p2 * (r2 + T(2) * u2);
    *dv = v * radial + T(2) * p2 * uv + p1 * (r2 + T(2) * v2);
  }
};

// OpenCV's full rational model:
// radial = (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6).
struct FullOpenCVModel : camera_internal::PerspectiveModel<FullOpenCVModel, 2> {
  static constexpr CameraModelId kModelId = CameraModelId::kFullOpenCV;
  static constexpr const char* kName = "FULL_OPENCV";
  static constexpr int kNumParams = 12;
  static constexpr const char* kParamsInfo = "fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6";
  template <typename T>
  static void Distortion(const T* extra, T u, T v, T* du, T* dv) {
    const T &k1 = extra[0], &k2 = extra[1], &p1 = extra[2], &p2 = extra[3];
    const T &k3 = extra[4], &k4 = extra[5], &k5 = extra[6], &k6 = extra[7];
    const T u2 = u * u, uv = u * v, v2 = v * v, r2 = u2 + v2;
    const T r4 = r2 * r2, r6 = r4 * r2;
    const T radial = (T(1) + k1 * r2 + k2 * r4 + k3 * r6) / (T(1) + k4 * r2 + k5 * r4 + k6 * r6);
    *du = u * radial + T(2) * p1 * uv + p2 * (r2 + T(2) * u2) - u;
    *dv = v * radial + T(2) * p2 * uv + p1 * (r2 + T(2) * v2) - v;
  }
};

// OpenCV's fisheye (equidistant) model, as COLMAP's OPENCV_FISHEYE:
// theta = atan2(|(u, v)|, w), theta_d = theta (1 + k1 theta^2 + k2 theta^4 +
// k3 theta^6 + k4 theta^8), x = fx theta_d u / |(u, v)| + cx (same for y).
// Unlike COLMAP it works on the 3D ray, so points beyond 90 degrees project.
struct OpenCVFisheyeModel {
  static constexpr CameraModelId kModelId = CameraModelId::kOpenCVFisheye;
  static constexpr const char* kName = "OPENCV_FISHEYE";
  static constexpr int kNumParams = 8;
  static constexpr const char* kParamsInfo = "fx, fy, cx, cy, k1, k2, k3, k4";
  static constexpr int kFocalCount = 2;
  static constexpr int kExtraIdx = 4;

  template <typename T>
  static T ThetaD(const T* extra, T theta) {
    const T t2 = theta * theta;
    return theta *
           (T(1) + t2 * (extra[0] + t2 * (extra[1] + t2 * (extra[2] + t2 * extra[3]))));
  }

  template <typename T>
  static bool ImgFromCam(const T* params, T u, T v, T w, T* x, T* y) {
    using std::atan2;
    using std::sqrt;
    const T r2 = u * u + v * v;
    T su, sv;  // theta_d * (u, v) / r, with the limit (u, v) / w at the axis.
    if (camera_internal::ScalarOf(r2) > 1e-30 * camera_internal::ScalarOf(w * w)) {
      const T r = sqrt(r2);
      const T theta = atan2(r, w);
      const T scale = ThetaD(params + kExtraIdx, theta) / r;
      su = u * scale;
      sv = v * scale;
    } else {
      if (!(w > T(0))) return false;
      su = u / w;
      sv = v / w;
    }
    *x = params[0] * su + params[2];
    *y = params[1] * sv + params[3];
    return true;
  }

  template <typename T>
  static bool CamFromImg(const T* params, T x, T y, T* u, T* v, T* w) {
    using std::abs;
    using std::cos;
    using std::sin;
    using std::sqrt;
    const T xd = (x - params[2]) / params[0];
    const T yd = (y - params[3]) / params[1];
    const T rd2 = xd * xd + yd * yd;
    if (!(camera_internal::ScalarOf(rd2) > 1e-30)) {
      *u = xd;
      *v = yd;
      *w = T(1);
      return true;
    }
    const T theta_d = sqrt(rd2);
    // Newton on theta_d(theta) = theta_d, from theta = theta_d, with an exact
    // derivative; theta_d(theta) is monotone for physical lenses.
    const T* k = params + kExtraIdx;
    T theta = theta_d;
    for (int i = 0; i < 50; ++i) {
      const T t2 = theta * theta;
      const T f = ThetaD(k, theta) - theta_d;
      const T df = T(1) + t2 * (T(3) * k[0] + t2 * (T(5) * k[1] + t2 * (T(7) * k[2] +
                                                                        t2 * T(9) * k[3])));
      if (camera_internal::ScalarOf(df) == 0.0) break;
      const T step = f / df;
      theta -= step;
      if (!(abs(camera_internal::ScalarOf(step)) > 1e-15 * (1 + camera_internal::ScalarOf(theta))))
        break;
    }
    const T s = sin(theta) / theta_d, c = cos(theta);
    if (camera_internal::ScalarOf(c) > 1e-12) {
      *u = xd * s / c;
      *v = yd * s / c;
      *w = T(1);
    } else {
      *u = xd * s;
      *v = yd * s;
      *w = c;
    }
    return true;
  }
};

// Calls f.template operator()<Model>() for the model with the given id; returns
// false for an unknown id. The one switch every runtime dispatch goes through.
template <typename F>
bool VisitCameraModel(CameraModelId model_id, F&& f) {
  switch (model_id) {
    case CameraModelId::kSimplePinhole: f(SimplePinholeModel()); return true;
    case CameraModelId::kPinhole: f(PinholeModel()); return true;
    case CameraModelId::kSimpleRadial: f(SimpleRadialModel()); return true;
    case CameraModelId::kRadial: f(RadialModel()); return true;
    case CameraModelId::kOpenCV: f(OpenCVModel()); return true;
    case CameraModelId::kOpenCVFisheye: f(OpenCVFisheyeModel()); return true;
    case CameraModelId::kFullOpenCV: f(FullOpenCVModel()); return true;
    default: return false;
  }
}

// Calls f(Model()) for every model, in id order.
template <typename F>
void ForEachCameraModel(F&& f) {
  f(SimplePinholeModel());
  f(PinholeModel());
  f(SimpleRadialModel());
  f(RadialModel());
  f(OpenCVModel());
  f(OpenCVFisheyeModel());
  f(FullOpenCVModel());
}

}  // namespace mvg
