// Per-view depth maps and the pixel-to-pixel transfer they allow.
//
// A depth map holds, for each pixel of a view, the camera-frame z (metres,
// along the optical axis, not the range along the ray) of the surface seen
// through the pixel centre; 0 where the ray hits nothing. Pixel (col, row) has
// its centre at COLMAP coordinates (col + 0.5, row + 0.5).
//
// File format (COLMAP's dense depth-map layout, lossless): the ASCII header
// "WIDTH&HEIGHT&1&" followed by WIDTH * HEIGHT little-endian float32 values,
// row-major, top row first. See docs/render.md.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"

namespace mvg {

struct DepthMap {
  int width = 0;
  int height = 0;
  std::vector<float> z;  // Row-major, top row first.
  float At(int col, int row) const { return z[static_cast<size_t>(row) * width + col]; }
};

bool WriteDepthMap(const std::string& path, const DepthMap& depth, std::string* error);
bool ReadDepthMap(const std::string& path, DepthMap* depth, std::string* error);

// Depth at the COLMAP position xy. At a pixel centre, that pixel's value
// (exact). Elsewhere, where the 2x2 pixels around xy all hold a surface whose
// depths agree within the relative tolerance and lie on one plane (every
// second difference of inverse depth over the 4x4 pixels around xy is below
// 1e-4 of it; holes count as failures), the inverse depth
// is interpolated bilinearly, which is exact on a plane for pinhole images
// (1/z is affine in the image there); elsewhere nullopt. So a value is only
// returned away from silhouettes, creases and holes.
std::optional<double> InterpolateDepth(const DepthMap& depth, const Eigen::Vector2d& xy,
                                       double relative_tolerance = 0.01);

// What a view knows of the truth: its camera, pose and depth map.
struct ViewTruth {
  Camera camera;
  Rigid3d cam_from_world;
  DepthMap depth;
};

// The world point seen at pixel xy of `view`: CamFromImg(xy) scaled to the
// interpolated depth. nullopt where InterpolateDepth gives none.
std::optional<Eigen::Vector3d> UnprojectPixel(const ViewTruth& view, const Eigen::Vector2d& xy,
                                              double relative_tolerance = 0.01);

struct TransferResult {
  Eigen::Vector2d xy_in_j = Eigen::Vector2d::Zero();  // ImgFromCam in view j.
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  double depth_in_j = 0;  // The point's z in camera j.
  bool inside_j = false;  // Projects inside view j's image.
  bool visible_in_j = false;  // Inside, and j's depth map agrees (not occluded).
};

// Maps pixel xy of view i to its true position in view j: unproject with i's
// depth, project with j's camera. visible_in_j needs j's depth at xy_in_j to
// agree with depth_in_j within `visibility_tolerance` (relative). nullopt if i
// has no usable depth at xy or the point is behind camera j.
std::optional<TransferResult> TransferPixel(const ViewTruth& view_i, const ViewTruth& view_j,
                                            const Eigen::Vector2d& xy_in_i,
                                            double visibility_tolerance = 0.01);

// True when the point (world) is seen by the view: it projects inside the
// image, in front, and the depth map there agrees with its z within the
// relative tolerance.
bool PointVisible(const ViewTruth& view, const Eigen::Vector3d& point_in_world,
                  double visibility_tolerance, Eigen::Vector2d* xy);

}  // namespace mvg
