#include "lib/camera/camera.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mvg {

std::optional<CameraModelId> CameraModelIdFromName(const std::string& name) {
  std::optional<CameraModelId> id;
  ForEachCameraModel([&](auto model) {
    if (name == decltype(model)::kName) id = decltype(model)::kModelId;
  });
  return id;
}

std::optional<CameraModelId> CameraModelIdFromInt(int id) {
  std::optional<CameraModelId> result;
  ForEachCameraModel([&](auto model) {
    if (id == static_cast<int>(decltype(model)::kModelId)) result = decltype(model)::kModelId;
  });
  return result;
}

std::string CameraModelName(CameraModelId model_id) {
  std::string name = "UNKNOWN";
  VisitCameraModel(model_id, [&](auto model) { name = decltype(model)::kName; });
  return name;
}

int NumParamsOfModel(CameraModelId model_id) {
  int n = -1;
  VisitCameraModel(model_id, [&](auto model) { n = decltype(model)::kNumParams; });
  return n;
}

std::string ParamsInfoOfModel(CameraModelId model_id) {
  std::string info;
  VisitCameraModel(model_id, [&](auto model) { info = decltype(model)::kParamsInfo; });
  return info;
}

std::string AllCameraModelNames() {
  std::string names;
  ForEachCameraModel([&](auto model) {
    if (!names.empty()) names += ", ";
    names += decltype(model)::kName;
  });
  return names;
}

Camera Camera::Create(camera_t camera_id, CameraModelId model_id, uint64_t width,
                      uint64_t height, std::vector<double> params) {
  const int num_params = NumParamsOfModel(model_id);
  if (num_params < 0) {
    throw std::invalid_argument("unknown camera model id " +
                                std::to_string(static_cast<int>(model_id)));
  }
  if (static_cast<int>(params.size()) != num_params) {
    throw std::invalid_argument(CameraModelName(model_id) + " takes " +
                                std::to_string(num_params) + " params, got " +
                                std::to_string(params.size()));
  }
  Camera camera;
  camera.camera_id = camera_id;
  camera.model_id = model_id;
  camera.width = width;
  camera.height = height;
  camera.params = std::move(params);
  return camera;
}

Camera Camera::CreateDefault(camera_t camera_id, CameraModelId model_id, double focal_length,
                             uint64_t width, uint64_t height) {
  const int num_params = NumParamsOfModel(model_id);
  if (num_params < 0) {
    throw std::invalid_argument("unknown camera model id " +
                                std::to_string(static_cast<int>(model_id)));
  }
  std::vector<double> params(num_params, 0.0);
  int num_focal = 1;
  VisitCameraModel(model_id, [&](auto model) { num_focal = decltype(model)::kFocalCount; });
  for (int i = 0; i < num_focal; ++i) params[i] = focal_length;
  params[num_focal] = width / 2.0;
  params[num_focal + 1] = height / 2.0;
  return Create(camera_id, model_id, width, height, std::move(params));
}

std::string Camera::ModelName() const { return CameraModelName(model_id); }

std::string Camera::Validate() const {
  const int num_params = NumParamsOfModel(model_id);
  std::ostringstream error;
  if (num_params < 0) {
    error << "unknown camera model id " << static_cast<int>(model_id);
  } else if (static_cast<int>(params.size()) != num_params) {
    error << ModelName() << " takes " << num_params << " params (" << ParamsInfoOfModel(model_id)
          << "), got " << params.size();
  } else if (width == 0 || height == 0) {
    error << "image size " << width << "x" << height << " is empty";
  } else {
    for (size_t i = 0; i < params.size(); ++i) {
      if (!std::isfinite(params[i])) {
        error << "param " << i << " is not finite: " << params[i];
        return error.str();
      }
    }
    for (int i = 0; i < NumFocalParams(); ++i) {
      if (!(params[i] > 0)) {
        error << "focal length must be positive, got " << params[i];
        return error.str();
      }
    }
  }
  return error.str();
}

int Camera::NumFocalParams() const {
  int num_focal = 1;
  if (!VisitCameraModel(model_id, [&](auto model) { num_focal = decltype(model)::kFocalCount; })) {
    throw std::invalid_argument("unknown camera model id " +
                                std::to_string(static_cast<int>(model_id)));
  }
  return num_focal;
}

double Camera::MeanFocalLength() const {
  return NumFocalParams() == 1 ? params.at(0) : 0.5 * (params.at(0) + params.at(1));
}

bool Camera::HasDistortion() const {
  for (size_t i = NumFocalParams() + 2; i < params.size(); ++i) {
    if (params[i] != 0) return true;
  }
  return false;
}

Eigen::Matrix3d Camera::CalibrationMatrix() const {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = FocalLengthX();
  K(1, 1) = FocalLengthY();
  K(0, 2) = PrincipalPointX();
  K(1, 2) = PrincipalPointY();
  return K;
}

std::optional<Eigen::Vector2d> Camera::ImgFromCam(const Eigen::Vector3d& point_in_cam) const {
  Eigen::Vector2d xy;
  bool ok = false;
  if (!VisitCameraModel(model_id, [&](auto model) {
        ok = decltype(model)::ImgFromCam(params.data(), point_in_cam.x(), point_in_cam.y(),
                                         point_in_cam.z(), &xy.x(), &xy.y());
      })) {
    throw std::invalid_argument("unknown camera model id " +
                                std::to_string(static_cast<int>(model_id)));
  }
  if (!ok) return std::nullopt;
  return xy;
}

Eigen::Vector3d Camera::CamFromImg(const Eigen::Vector2d& xy) const {
  Eigen::Vector3d ray;
  if (!VisitCameraModel(model_id, [&](auto model) {
        decltype(model)::CamFromImg(params.data(), xy.x(), xy.y(), &ray.x(), &ray.y(),
                                    &ray.z());
      })) {
    throw std::invalid_argument("unknown camera model id " +
                                std::to_string(static_cast<int>(model_id)));
  }
  return ray;
}

}  // namespace mvg
