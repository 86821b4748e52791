#include "lib/io/depth_map.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "lib/util/atomic_file.h"

namespace mvg {
namespace {
// Relative second difference of inverse depth between neighbouring pixels
// above which they are taken to lie on different surfaces. Float32 depths
// give about 1e-7, a sphere of radius R seen at distance z with pixel
// footprint a about a^2 / (R z); a crease between two faces 1e-3 and more.
// Below it, bilinear interpolation errs by at most an eighth of it.
constexpr double kPlanarityTolerance = 1e-4;
}  // namespace

bool WriteDepthMap(const std::string& path, const DepthMap& depth, std::string* error) {
  AtomicFile file(path);
  if (!file.ok()) {
    *error = "cannot write " + path;
    return false;
  }
  file.stream() << depth.width << '&' << depth.height << "&1&";
  // x86 and every platform we build on is little-endian; the format says so.
  static_assert(sizeof(float) == 4, "float32 expected");
  file.stream().write(reinterpret_cast<const char*>(depth.z.data()),
                      static_cast<std::streamsize>(depth.z.size() * sizeof(float)));
  return file.Commit(error);
}

bool ReadDepthMap(const std::string& path, DepthMap* depth, std::string* error) {
  std::string content;
  if (!ReadFileToString(path, &content, error)) return false;
  // Header: three '&'-terminated decimal integers.
  size_t pos = 0;
  long fields[3] = {0, 0, 0};
  for (int f = 0; f < 3; ++f) {
    const size_t amp = content.find('&', pos);
    if (amp == std::string::npos || amp == pos || amp - pos > 9) {
      *error = path + ": not a depth map (header WIDTH&HEIGHT&1& expected)";
      return false;
    }
    for (size_t k = pos; k < amp; ++k) {
      if (content[k] < '0' || content[k] > '9') {
        *error = path + ": bad depth-map header field '" + content.substr(pos, amp - pos) + "'";
        return false;
      }
    }
    fields[f] = std::stol(content.substr(pos, amp - pos));
    pos = amp + 1;
  }
  if (fields[0] <= 0 || fields[1] <= 0 || fields[2] != 1) {
    *error = path + ": depth map must be WIDTH&HEIGHT&1& with positive size, got " +
             std::to_string(fields[0]) + "&" + std::to_string(fields[1]) + "&" + std::to_string(fields[2]) + "&";
    return false;
  }
  const size_t count = static_cast<size_t>(fields[0]) * fields[1];
  if (content.size() - pos != count * sizeof(float)) {
    *error = path + ": expected " + std::to_string(count * 4) + " bytes of float32 after the header, found " +
             std::to_string(content.size() - pos);
    return false;
  }
  depth->width = static_cast<int>(fields[0]);
  depth->height = static_cast<int>(fields[1]);
  depth->z.resize(count);
  std::memcpy(depth->z.data(), content.data() + pos, count * sizeof(float));
  return true;
}

std::optional<double> InterpolateDepth(const DepthMap& depth, const Eigen::Vector2d& xy,
                                       double relative_tolerance) {
  // Pixel centres sit at +0.5: array coordinates are xy - 0.5.
  const double ax = xy.x() - 0.5, ay = xy.y() - 0.5;
  if (!(ax >= 0 && ay >= 0 && ax <= depth.width - 1 && ay <= depth.height - 1)) {
    // Within half a pixel of the border: the nearest pixel alone.
    if (!(xy.x() >= 0 && xy.y() >= 0 && xy.x() <= depth.width && xy.y() <= depth.height)) return std::nullopt;
    const int col = std::min(depth.width - 1, static_cast<int>(xy.x()));
    const int row = std::min(depth.height - 1, static_cast<int>(xy.y()));
    const float z = depth.At(col, row);
    if (z <= 0) return std::nullopt;
    return z;
  }
  const int x0 = std::min(depth.width - 2 < 0 ? 0 : depth.width - 2, static_cast<int>(std::floor(ax)));
  const int y0 = std::min(depth.height - 2 < 0 ? 0 : depth.height - 2, static_cast<int>(std::floor(ay)));
  const int x1 = std::min(x0 + 1, depth.width - 1), y1 = std::min(y0 + 1, depth.height - 1);
  const double fx = ax - x0, fy = ay - y0;
  // At a pixel centre the stored value is exact: no interpolation.
  if (std::abs(ax - std::round(ax)) < 1e-9 && std::abs(ay - std::round(ay)) < 1e-9) {
    const float z = depth.At(static_cast<int>(std::round(ax)), static_cast<int>(std::round(ay)));
    if (z <= 0) return std::nullopt;
    return z;
  }
  const double z00 = depth.At(x0, y0), z10 = depth.At(x1, y0), z01 = depth.At(x0, y1), z11 = depth.At(x1, y1);
  const double zmin = std::min(std::min(z00, z10), std::min(z01, z11));
  const double zmax = std::max(std::max(z00, z10), std::max(z01, z11));
  if (!(zmin > 0) || zmax > zmin * (1 + relative_tolerance)) return std::nullopt;
  // One plane: inverse depth is affine there, so its second differences
  // vanish over the 4x4 pixels around xy (2x2 alone cannot see a crease
  // that runs along a pixel row); a crease or a step does not.
  const double i00 = 1 / z00, i10 = 1 / z10, i01 = 1 / z01, i11 = 1 / z11;
  const double limit = kPlanarityTolerance * i00;
  if (std::abs(i00 + i11 - i10 - i01) > limit) return std::nullopt;
  const auto inv_at = [&](int col, int row) -> double {
    const float z = depth.At(std::clamp(col, 0, depth.width - 1), std::clamp(row, 0, depth.height - 1));
    return z > 0 ? 1.0 / z : -1e30;  // A hole fails every test below.
  };
  for (int row : {y0, y1}) {
    if (std::abs(inv_at(x0 - 1, row) - 2 * inv_at(x0, row) + inv_at(x1, row)) > limit ||
        std::abs(inv_at(x0, row) - 2 * inv_at(x1, row) + inv_at(x1 + 1, row)) > limit) {
      return std::nullopt;
    }
  }
  for (int col : {x0, x1}) {
    if (std::abs(inv_at(col, y0 - 1) - 2 * inv_at(col, y0) + inv_at(col, y1)) > limit ||
        std::abs(inv_at(col, y0) - 2 * inv_at(col, y1) + inv_at(col, y1 + 1)) > limit) {
      return std::nullopt;
    }
  }
  const double inv = (1 - fx) * (1 - fy) * i00 + fx * (1 - fy) * i10 + (1 - fx) * fy * i01 + fx * fy * i11;
  return 1.0 / inv;
}

std::optional<Eigen::Vector3d> UnprojectPixel(const ViewTruth& view, const Eigen::Vector2d& xy,
                                              double relative_tolerance) {
  const std::optional<double> z = InterpolateDepth(view.depth, xy, relative_tolerance);
  if (!z) return std::nullopt;
  const Eigen::Vector3d ray = view.camera.CamFromImg(xy);
  if (!(ray.z() > 0)) return std::nullopt;
  const Eigen::Vector3d point_in_cam = ray * (*z / ray.z());
  return view.cam_from_world.Inverse() * point_in_cam;
}

bool PointVisible(const ViewTruth& view, const Eigen::Vector3d& point_in_world,
                  double visibility_tolerance, Eigen::Vector2d* xy) {
  const Eigen::Vector3d point_in_cam = view.cam_from_world * point_in_world;
  if (!(point_in_cam.z() > 0)) return false;
  const std::optional<Eigen::Vector2d> projected = view.camera.ImgFromCam(point_in_cam);
  if (!projected) return false;
  if (xy) *xy = *projected;
  if (!(projected->x() >= 0 && projected->y() >= 0 && projected->x() < view.camera.width &&
        projected->y() < view.camera.height)) {
    return false;
  }
  // The nearest pixel's depth, not an interpolation: visibility must hold at
  // silhouettes too, where one side of the 2x2 neighbourhood is another surface.
  const int col = std::min<int>(view.depth.width - 1, static_cast<int>(projected->x()));
  const int row = std::min<int>(view.depth.height - 1, static_cast<int>(projected->y()));
  const std::optional<double> interpolated = InterpolateDepth(view.depth, *projected, visibility_tolerance);
  const double z = interpolated ? *interpolated : view.depth.At(col, row);
  if (!(z > 0)) return false;
  return std::abs(z - point_in_cam.z()) <= visibility_tolerance * point_in_cam.z();
}

std::optional<TransferResult> TransferPixel(const ViewTruth& view_i, const ViewTruth& view_j,
                                            const Eigen::Vector2d& xy_in_i,
                                            double visibility_tolerance) {
  const std::optional<Eigen::Vector3d> point = UnprojectPixel(view_i, xy_in_i, visibility_tolerance);
  if (!point) return std::nullopt;
  const Eigen::Vector3d point_in_j = view_j.cam_from_world * *point;
  if (!(point_in_j.z() > 0)) return std::nullopt;
  const std::optional<Eigen::Vector2d> xy = view_j.camera.ImgFromCam(point_in_j);
  if (!xy) return std::nullopt;
  TransferResult result;
  result.point_in_world = *point;
  result.xy_in_j = *xy;
  result.depth_in_j = point_in_j.z();
  result.inside_j = xy->x() >= 0 && xy->y() >= 0 && xy->x() < view_j.camera.width &&
                    xy->y() < view_j.camera.height;
  result.visible_in_j = result.inside_j && PointVisible(view_j, *point, visibility_tolerance, nullptr);
  return result;
}

}  // namespace mvg
