// A runtime camera: COLMAP model id, image size and parameters, dispatching
// to the templated models of models.h through one switch.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lib/camera/models.h"

namespace mvg {

using camera_t = uint32_t;
constexpr camera_t kInvalidCameraId = std::numeric_limits<camera_t>::max();

struct Camera {
  camera_t camera_id = kInvalidCameraId;
  CameraModelId model_id = CameraModelId::kInvalid;
  uint64_t width = 0;
  uint64_t height = 0;
  std::vector<double> params;

  // A camera of the given model with params in COLMAP's order. Throws
  // std::invalid_argument on an unknown model or a wrong number of params.
  static Camera Create(camera_t camera_id, CameraModelId model_id, uint64_t width,
                       uint64_t height, std::vector<double> params);
  // A model with focal length f, principal point at the image centre and zero
  // distortion (COLMAP's InitializeWithId).
  static Camera CreateDefault(camera_t camera_id, CameraModelId model_id, double focal_length,
                              uint64_t width, uint64_t height);

  std::string ModelName() const;
  // Empty when the camera is usable, else what is wrong (unknown model, wrong
  // number of params, zero size, non-finite or non-positive focal length).
  std::string Validate() const;

  // Project a camera-frame point; nullopt behind the camera.
  std::optional<Eigen::Vector2d> ImgFromCam(const Eigen::Vector3d& point_in_cam) const;
  // The ray through a pixel, (u, v, 1) whenever it points forward.
  Eigen::Vector3d CamFromImg(const Eigen::Vector2d& xy) const;

  // Focal params (1 or 2) and principal point, by the model's layout.
  int NumFocalParams() const;
  double MeanFocalLength() const;
  double FocalLengthX() const { return params.at(0); }
  double FocalLengthY() const { return params.at(NumFocalParams() - 1); }
  double PrincipalPointX() const { return params.at(NumFocalParams()); }
  double PrincipalPointY() const { return params.at(NumFocalParams() + 1); }
  // Parameters after focal and principal point (distortion).
  bool HasDistortion() const;
  // K = [fx 0 cx; 0 fy cy; 0 0 1].
  Eigen::Matrix3d CalibrationMatrix() const;
  // An error threshold in pixels expressed on the normalized image plane.
  double ImgToNormalizedThreshold(double threshold_px) const {
    return threshold_px / MeanFocalLength();
  }
};

// COLMAP's model names and ids. NumParamsOfModel returns -1 for unknown ids.
std::optional<CameraModelId> CameraModelIdFromName(const std::string& name);
std::optional<CameraModelId> CameraModelIdFromInt(int id);
std::string CameraModelName(CameraModelId model_id);
int NumParamsOfModel(CameraModelId model_id);
std::string ParamsInfoOfModel(CameraModelId model_id);
// "SIMPLE_PINHOLE, PINHOLE, ..." for help texts and errors.
std::string AllCameraModelNames();

}  // namespace mvg
