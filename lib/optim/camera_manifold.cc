#include "lib/optim/camera_manifold.h"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace mvg {

CameraTangent CameraTangentOf(const Camera& camera, const CameraRefinement& refinement) {
  CameraTangent tangent;
  const int num_focal = camera.NumFocalParams();
  const int num_params = static_cast<int>(camera.params.size());
  const bool tie = num_focal == 2 && refinement.focal_length && !refinement.aspect_ratio;
  for (int k = 0; k < num_params; ++k) {
    const bool free = k < num_focal       ? refinement.focal_length
                      : k < num_focal + 2 ? refinement.principal_point
                                          : refinement.extra_params;
    if (free && !(tie && k == 1)) tangent.free.push_back(k);
  }
  if (tie) tangent.fy_per_fx = camera.params[1] / camera.params[0];
  return tangent;
}

CameraParamsManifold::CameraParamsManifold(int num_params, CameraTangent tangent)
    : num_params_(num_params), tangent_(std::move(tangent)) {
  const std::vector<int>& free = tangent_.free;
  if (!std::is_sorted(free.begin(), free.end()) || (!free.empty() && (free.front() < 0 || free.back() >= num_params))) {
    throw std::invalid_argument("CameraParamsManifold: free indices must be ascending and in range");
  }
  if (tangent_.fy_per_fx != 0 && (num_params < 2 || free.empty() || free.front() != 0 ||
                                  (free.size() > 1 && free[1] == 1) || !(tangent_.fy_per_fx > 0))) {
    throw std::invalid_argument("CameraParamsManifold: a tied fy needs fx free, fy not, and a positive ratio");
  }
}

bool CameraParamsManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  std::copy_n(x, num_params_, x_plus_delta);
  for (size_t t = 0; t < tangent_.free.size(); ++t) x_plus_delta[tangent_.free[t]] += delta[t];
  if (tangent_.fy_per_fx != 0) x_plus_delta[1] += tangent_.fy_per_fx * delta[0];
  return true;
}

// Row-major, ambient x tangent.
bool CameraParamsManifold::PlusJacobian(const double* /*x*/, double* jacobian) const {
  const int m = TangentSize();
  std::fill_n(jacobian, num_params_ * m, 0.0);
  for (int t = 0; t < m; ++t) jacobian[tangent_.free[t] * m + t] = 1;
  if (tangent_.fy_per_fx != 0) jacobian[1 * m + 0] = tangent_.fy_per_fx;
  return true;
}

bool CameraParamsManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  for (size_t t = 0; t < tangent_.free.size(); ++t) y_minus_x[t] = y[tangent_.free[t]] - x[tangent_.free[t]];
  if (tangent_.fy_per_fx != 0) {
    const double r = tangent_.fy_per_fx;
    y_minus_x[0] = ((y[0] - x[0]) + r * (y[1] - x[1])) / (1 + r * r);
  }
  return true;
}

// Row-major, tangent x ambient: the pseudo-inverse of PlusJacobian.
bool CameraParamsManifold::MinusJacobian(const double* /*x*/, double* jacobian) const {
  const int m = TangentSize();
  std::fill_n(jacobian, m * num_params_, 0.0);
  for (int t = 0; t < m; ++t) jacobian[t * num_params_ + tangent_.free[t]] = 1;
  if (tangent_.fy_per_fx != 0) {
    const double r = tangent_.fy_per_fx;
    jacobian[0] = 1 / (1 + r * r);
    jacobian[1] = r / (1 + r * r);
  }
  return true;
}

}  // namespace mvg
