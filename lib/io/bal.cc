#include "lib/io/bal.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "lib/geometry/rotation.h"
#include "lib/util/atomic_file.h"
#include "lib/util/text.h"

namespace mvg {
namespace {

// diag(1, -1, -1): a rotation by 180 degrees about x, its own inverse.
const Eigen::Matrix3d kFlipYZ = Eigen::Vector3d(1, -1, -1).asDiagonal();

struct BalObservation {
  uint64_t camera_index, point_index;
  double u, v;
};

}  // namespace

constexpr double kMaxBalCoordinate = 1e8;

bool ReadBal(const std::string& path, Reconstruction* reconstruction, std::string* error) {
  try {
    TextReader reader(path);
    std::vector<std::string> tokens;
    reader.ExpectTokens(&tokens, "header 'num_cameras num_points num_observations'");
    if (tokens.size() != 3) reader.Fail("header must be 'num_cameras num_points num_observations'");
    const uint64_t num_cameras = reader.ToUint(tokens[0], "num_cameras");
    const uint64_t num_points = reader.ToUint(tokens[1], "num_points");
    const uint64_t num_observations = reader.ToUint(tokens[2], "num_observations");
    if (num_cameras == 0 || num_points == 0) reader.Fail("empty problem");
    if (num_cameras >= kInvalidImageId) reader.Fail("too many cameras: " + tokens[0]);
    // Each observation takes at least "0 0 0 0\n".
    reader.CheckCount(num_observations, 8, "num_observations");
    std::vector<BalObservation> observations;
    observations.reserve(std::min<uint64_t>(num_observations, 1 << 24));
    for (uint64_t i = 0; i < num_observations; ++i) {
      reader.ExpectTokens(&tokens, "observation " + std::to_string(i) +
                                       " 'camera_index point_index x y'");
      if (tokens.size() != 4) reader.Fail("observation must be 'camera_index point_index x y'");
      BalObservation obs;
      obs.camera_index = reader.ToUint(tokens[0], "camera_index");
      obs.point_index = reader.ToUint(tokens[1], "point_index");
      if (obs.camera_index >= num_cameras) {
        reader.Fail("camera_index " + tokens[0] + " out of range (" + std::to_string(num_cameras) + " cameras)");
      }
      if (obs.point_index >= num_points) {
        reader.Fail("point_index " + tokens[1] + " out of range (" + std::to_string(num_points) + " points)");
      }
      obs.u = reader.ToDouble(tokens[2], "x");
      obs.v = reader.ToDouble(tokens[3], "y");
      // The image size is derived from the largest |x|, |y| (found by
      // fuzz_bal: x = 5.5e71 overflowed the uint64 width).
      if (!(std::abs(obs.u) <= kMaxBalCoordinate && std::abs(obs.v) <= kMaxBalCoordinate)) {
        reader.Fail("observation " + tokens[2] + " " + tokens[3] + " is beyond +-10^8 pixels");
      }
      observations.push_back(obs);
    }
    // Parameters: whitespace-separated numbers, one a line in the canonical
    // files but any layout is accepted.
    // Each parameter takes at least "0\n": 18 bytes a camera, 6 a point.
    reader.CheckCount(num_cameras, 18, "num_cameras");
    reader.CheckCount(num_points, 6, "num_points");
    std::vector<double> values;
    const uint64_t num_values = 9 * num_cameras + 3 * num_points;
    values.reserve(num_values);
    while (values.size() < num_values) {
      reader.ExpectTokens(&tokens, "parameter " + std::to_string(values.size()) + " of " +
                                       std::to_string(num_values));
      for (const std::string& token : tokens) {
        if (values.size() == num_values) reader.Fail("more parameters than the header declares");
        values.push_back(reader.ToDouble(token, "parameter"));
      }
    }
    if (reader.NextTokens(&tokens)) reader.Fail("trailing data after the last point");

    // The image extent each camera's observations need.
    std::vector<double> max_abs_u(num_cameras, 0), max_abs_v(num_cameras, 0);
    for (const BalObservation& obs : observations) {
      max_abs_u[obs.camera_index] = std::max(max_abs_u[obs.camera_index], std::abs(obs.u));
      max_abs_v[obs.camera_index] = std::max(max_abs_v[obs.camera_index], std::abs(obs.v));
    }
    Reconstruction result;
    for (uint64_t c = 0; c < num_cameras; ++c) {
      const double* p = &values[9 * c];
      const camera_t id = static_cast<camera_t>(c + 1);
      // Even sizes keep cx, cy integers, so u + cx - cx == u exactly for
      // |u| < 2^52 / cx, and the round trip to BAL is exact.
      const uint64_t width = 2 * (static_cast<uint64_t>(std::ceil(max_abs_u[c])) + 1);
      const uint64_t height = 2 * (static_cast<uint64_t>(std::ceil(max_abs_v[c])) + 1);
      if (!(p[6] > 0)) {
        std::ostringstream what;
        what << path << ": camera " << c << " has a non-positive focal length " << p[6];
        throw ParseError(what.str());
      }
      result.cameras[id] = Camera::Create(id, CameraModelId::kRadial, width, height,
                                          {p[6], width / 2.0, height / 2.0, p[7], p[8]});
      Image image;
      image.image_id = id;
      image.camera_id = id;
      char name[32];
      std::snprintf(name, sizeof(name), "bal_%05llu", static_cast<unsigned long long>(c));
      image.name = name;
      const Eigen::Matrix3d bal_rotation = RotationFromAngleAxis(Eigen::Vector3d(p[0], p[1], p[2]));
      image.cam_from_world = Rigid3d(Eigen::Quaterniond(kFlipYZ * bal_rotation).normalized(),
                                     kFlipYZ * Eigen::Vector3d(p[3], p[4], p[5]));
      result.images[id] = std::move(image);
    }
    for (uint64_t k = 0; k < num_points; ++k) {
      Point3D& point3D = result.points3D[k + 1];
      const double* x = &values[9 * num_cameras + 3 * k];
      point3D.xyz = Eigen::Vector3d(x[0], x[1], x[2]);
      point3D.color = {128, 128, 128};
    }
    for (const BalObservation& obs : observations) {
      const image_t image_id = static_cast<image_t>(obs.camera_index + 1);
      Image& image = result.images[image_id];
      const Camera& camera = result.cameras[image.camera_id];
      Point2D point2D;
      point2D.xy = Eigen::Vector2d(obs.u + camera.params[1], camera.params[2] - obs.v);
      point2D.point3D_id = obs.point_index + 1;
      result.points3D[point2D.point3D_id].track.push_back(
          {image_id, static_cast<point2D_t>(image.points2D.size())});
      image.points2D.push_back(point2D);
    }
    for (const auto& [id, point3D] : result.points3D) {
      if (point3D.track.empty()) {
        throw ParseError(path + ": point " + std::to_string(id - 1) + " has no observations");
      }
    }
    result.UpdatePointErrors();
    *reconstruction = std::move(result);
    return true;
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
}

bool WriteBal(const Reconstruction& model, const std::string& path, std::string* error,
              const std::string& comment) {
  // Unregistered images are not part of a model file.
  Reconstruction storage;
  const Reconstruction& reconstruction = model.RegisteredOnly(&storage);
  // BAL indices are dense: map ids to 0.. in id order.
  std::map<image_t, uint64_t> camera_index;
  for (const auto& [image_id, image] : reconstruction.images) {
    const Camera& camera = reconstruction.cameras.at(image.camera_id);
    const bool ok = camera.model_id == CameraModelId::kSimplePinhole ||
                    camera.model_id == CameraModelId::kSimpleRadial ||
                    camera.model_id == CameraModelId::kRadial ||
                    (camera.model_id == CameraModelId::kPinhole && camera.params[0] == camera.params[1]);
    if (!ok) {
      *error = "BAL cannot represent camera " + std::to_string(camera.camera_id) + " (" +
               camera.ModelName() + "); use SIMPLE_PINHOLE, SIMPLE_RADIAL or RADIAL";
      return false;
    }
    const size_t index = camera_index.size();
    camera_index[image_id] = index;
  }
  std::map<point3D_t, uint64_t> point_index;
  size_t num_observations = 0;
  for (const auto& [point3D_id, point3D] : reconstruction.points3D) {
    const size_t index = point_index.size();
    point_index[point3D_id] = index;
    num_observations += point3D.track.size();
  }
  // BAL's canonical order: observations sorted by camera, then by point.
  std::vector<std::pair<std::pair<uint64_t, uint64_t>, Eigen::Vector2d>> observations;
  observations.reserve(num_observations);
  for (const auto& [point3D_id, point3D] : reconstruction.points3D) {
    for (const TrackElement& element : point3D.track) {
      const Image& image = reconstruction.images.at(element.image_id);
      const Camera& camera = reconstruction.cameras.at(image.camera_id);
      const Eigen::Vector2d& xy = image.points2D.at(element.point2D_idx).xy;
      const double cx = camera.PrincipalPointX(), cy = camera.PrincipalPointY();
      observations.push_back({{camera_index.at(element.image_id), point_index.at(point3D_id)},
                              Eigen::Vector2d(xy.x() - cx, cy - xy.y())});
    }
  }
  std::stable_sort(observations.begin(), observations.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::ostringstream out;
  (void)comment;  // BAL has no comment syntax; readers take the first line as the header.
  out << reconstruction.images.size() << " " << reconstruction.points3D.size() << " "
      << num_observations << "\n";
  for (const auto& [indices, uv] : observations) {
    out << indices.first << " " << indices.second << " " << FormatDouble(uv.x()) << " "
        << FormatDouble(uv.y()) << "\n";
  }
  for (const auto& [image_id, image] : reconstruction.images) {
    const Camera& camera = reconstruction.cameras.at(image.camera_id);
    const Eigen::Matrix3d bal_rotation = kFlipYZ * image.cam_from_world.rotation.toRotationMatrix();
    const Eigen::Vector3d bal_translation = kFlipYZ * image.cam_from_world.translation;
    const Eigen::Vector3d angle_axis = AngleAxisFromRotation(bal_rotation);
    double k1 = 0, k2 = 0;
    if (camera.model_id == CameraModelId::kSimpleRadial) k1 = camera.params[3];
    if (camera.model_id == CameraModelId::kRadial) {
      k1 = camera.params[3];
      k2 = camera.params[4];
    }
    for (double v : {angle_axis.x(), angle_axis.y(), angle_axis.z(), bal_translation.x(),
                     bal_translation.y(), bal_translation.z(), camera.params[0], k1, k2}) {
      out << FormatDouble(v) << "\n";
    }
  }
  for (const auto& [point3D_id, point3D] : reconstruction.points3D) {
    for (int k = 0; k < 3; ++k) out << FormatDouble(point3D.xyz(k)) << "\n";
  }
  return WriteFileAtomic(path, out.str(), error);
}

}  // namespace mvg
