// Synthetic calibration data with exact truth: board poses that keep every
// corner in view, their exact projections, and rasterized images.
#pragma once

#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "lib/calib/calibrate.h"
#include "lib/calib/target.h"
#include "lib/geometry/rotation.h"
#include "tests/test_util.h"

namespace mvg::test {

// A random cam_from_target that puts the whole board in the image with a
// margin, at depth_range, tilted up to max_tilt_deg, its centre at a random
// pixel so that views cover the image, corners included.
inline Rigid3d RandomBoardPose(std::mt19937_64& rng, const Camera& camera, const ChessboardSpec& board,
                               double min_depth, double max_depth, double max_tilt_deg, double margin_px = 8,
                               double min_tilt_deg = 10) {
  const Eigen::Vector3d board_center((board.cols - 1) * board.square / 2, (board.rows - 1) * board.square / 2, 0);
  const std::vector<Eigen::Vector3d> corners = board.CornerPoints();
  // A quarter of the views go to the image's corners (where distortion is
  // strongest and least constrained), the rest anywhere.
  const int region = static_cast<int>(rng() % 8);
  for (int attempt = 0; attempt < 100000; ++attempt) {
    Eigen::Vector2d center_px = UniformVector2(rng, {0, 0}, {camera.width, camera.height});
    if (region < 4 && attempt < 50000) {
      const double fx = Uniform(rng, 0, 0.3), fy = Uniform(rng, 0, 0.3);
      center_px = Eigen::Vector2d((region & 1 ? 1 - fx : fx) * camera.width, (region & 2 ? 1 - fy : fy) * camera.height);
    }
    const Eigen::Vector3d ray = camera.CamFromImg(center_px).normalized();
    if (ray.z() < 0.2) continue;
    const double depth = Uniform(rng, min_depth, max_depth);
    // Target z along the ray, then tilt and spin.
    const Eigen::Quaterniond facing = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray);
    const Eigen::Vector2d tilt_axis_xy = UniformVector2(rng, {-1, -1}, {1, 1});
    const Eigen::Vector3d tilt_axis(tilt_axis_xy.x(), tilt_axis_xy.y(), 0);
    const Eigen::Quaterniond tilt(Eigen::AngleAxisd(DegToRad(Uniform(rng, min_tilt_deg, max_tilt_deg)), tilt_axis.normalized()));
    const Eigen::Quaterniond spin(Eigen::AngleAxisd(Uniform(rng, -0.5, 0.5), Eigen::Vector3d::UnitZ()));
    const Eigen::Quaterniond rotation = (facing * tilt * spin).normalized();
    const Rigid3d cam_from_target(rotation, depth * ray - rotation * board_center);
    bool inside = true;
    // Corner views must reach into their image corner, where the distortion
    // model would otherwise extrapolate.
    const Eigen::Vector2d image_corner((region & 1) ? camera.width : 0.0, (region & 2) ? camera.height : 0.0);
    double nearest_to_image_corner = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& X : corners) {
      const Eigen::Vector3d in_cam = cam_from_target * X;
      const auto xy = camera.ImgFromCam(in_cam);
      if (!xy || in_cam.z() <= 0 || xy->x() < margin_px || xy->y() < margin_px ||
          xy->x() > camera.width - margin_px || xy->y() > camera.height - margin_px) {
        inside = false;
        break;
      }
      nearest_to_image_corner = std::min(nearest_to_image_corner, (*xy - image_corner).norm());
    }
    if (inside && region < 4 && attempt < 50000 && nearest_to_image_corner > 2.5 * margin_px + 0.06 * camera.width) {
      continue;
    }
    if (inside) return cam_from_target;
  }
  ADD_FAILURE() << "no board pose fits the image";
  return Rigid3d();
}

// A cam_from_target that puts the board point `on_board` at pixel anchor_px,
// `distance` along its ray, the board facing the camera along that ray and
// then tilted by tilt_deg about an in-plane axis at tilt_axis_rad, spun by
// spin_rad about its normal. The board may reach out of the image.
inline Rigid3d BoardPoseThrough(const Camera& camera, const Eigen::Vector2d& anchor_px, const Eigen::Vector3d& on_board,
                                double distance, double tilt_deg, double tilt_axis_rad, double spin_rad) {
  const Eigen::Vector3d ray = camera.CamFromImg(anchor_px).normalized();
  const Eigen::Quaterniond facing = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray);
  const Eigen::Quaterniond tilt(Eigen::AngleAxisd(DegToRad(tilt_deg),
                                                  Eigen::Vector3d(std::cos(tilt_axis_rad), std::sin(tilt_axis_rad), 0)));
  const Eigen::Quaterniond spin(Eigen::AngleAxisd(spin_rad, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond rotation = (facing * tilt * spin).normalized();
  return Rigid3d(rotation, distance * ray - rotation * on_board);
}

// Board corners a detector can be expected to see: in front, inside the
// image by margin_px, and on a part of the board not seen more edge-on than
// max_incidence_deg.
inline std::vector<int> VisibleCorners(const Camera& camera, const std::vector<Eigen::Vector3d>& corners,
                                       const Rigid3d& cam_from_target, double margin_px, double max_incidence_deg = 70) {
  std::vector<int> visible;
  const Eigen::Vector3d normal_in_cam = cam_from_target.rotation * Eigen::Vector3d::UnitZ();
  for (size_t k = 0; k < corners.size(); ++k) {
    const Eigen::Vector3d in_cam = cam_from_target * corners[k];
    if (in_cam.z() <= 0) continue;
    if (AngleBetweenDeg(in_cam, normal_in_cam) > max_incidence_deg) continue;
    const auto xy = camera.ImgFromCam(in_cam);
    if (!xy || xy->x() < margin_px || xy->y() < margin_px || xy->x() > camera.width - margin_px ||
        xy->y() > camera.height - margin_px) {
      continue;
    }
    // Not folded back by a distortion polynomial that turns around.
    if ((camera.CamFromImg(*xy).normalized() - in_cam.normalized()).norm() > 1e-6) continue;
    visible.push_back(static_cast<int>(k));
  }
  return visible;
}

// Poses of a ChArUco board for a sequence that covers the whole image,
// corners and edges included, with partly visible boards: view v is
// anchored at one of the four image corners (v % 10 < 4), one of the four
// edge midpoints (v % 10 < 8) or anywhere, and puts a random board point
// there. A corner or edge view must have a visible corner (VisibleCorners,
// margin_px) within reach_px of its anchor; every view needs min_corners
// visible corners. Board distances in [min_distance, max_distance], tilts
// from facing the camera in [min_tilt_deg, max_tilt_deg].
inline std::vector<Rigid3d> CoveringCharucoPoses(std::mt19937_64& rng, const Camera& camera, const CharucoSpec& board,
                                                 int num_views, double min_distance, double max_distance,
                                                 double margin_px, double reach_px, int min_corners = 16,
                                                 double min_tilt_deg = 10, double max_tilt_deg = 40) {
  const std::vector<Eigen::Vector3d> corners = board.CornerPoints();
  const double w = static_cast<double>(camera.width), h = static_cast<double>(camera.height);
  const Eigen::Vector2d anchors[8] = {{0, 0}, {w, 0}, {0, h}, {w, h}, {w / 2, 0}, {w / 2, h}, {0, h / 2}, {w, h / 2}};
  std::vector<Rigid3d> poses;
  for (int v = 0; v < num_views; ++v) {
    const int kind = v % 10;
    bool found = false;
    for (int attempt = 0; attempt < 20000 && !found; ++attempt) {
      Eigen::Vector2d anchor = UniformVector2(rng, {0.15 * w, 0.15 * h}, {0.85 * w, 0.85 * h});
      if (kind < 8) anchor = anchors[kind];
      // The point of the board at the anchor, at least 1.5 squares inside.
      const Eigen::Vector2d on_board_xy =
          board.square * UniformVector2(rng, {1.5, 1.5}, {board.CornerCols() - 2.5, board.CornerRows() - 2.5});
      const Eigen::Vector3d on_board(on_board_xy.x(), on_board_xy.y(), 0);
      const double spin = Uniform(rng, -0.6, 0.6), tilt_axis = Uniform(rng, 0, 2 * M_PI);  // gcc's order (test_util.h)
      const double tilt_deg = Uniform(rng, min_tilt_deg, max_tilt_deg), distance = Uniform(rng, min_distance, max_distance);
      const Rigid3d pose = BoardPoseThrough(camera, anchor, on_board, distance, tilt_deg, tilt_axis, spin);
      const std::vector<int> visible = VisibleCorners(camera, corners, pose, margin_px);
      if (static_cast<int>(visible.size()) < min_corners) continue;
      if (kind < 8) {
        double nearest = std::numeric_limits<double>::infinity();
        for (int k : visible) nearest = std::min(nearest, (*camera.ImgFromCam(pose * corners[k]) - anchor).norm());
        if (nearest > reach_px) continue;
      }
      poses.push_back(pose);
      found = true;
    }
    if (!found) ADD_FAILURE() << "no board pose for view " << v;
  }
  return poses;
}

// Grid pixels (step_px apart) inside the convex hull of `points`: the part of
// the image a calibration has data for.
inline std::vector<Eigen::Vector2d> GridInsideHull(const std::vector<Eigen::Vector2d>& points, const Camera& camera,
                                                   double step_px = 16) {
  std::vector<cv::Point2f> cv_points, hull;
  for (const Eigen::Vector2d& p : points) cv_points.emplace_back(p.x(), p.y());
  cv::convexHull(cv_points, hull);
  std::vector<Eigen::Vector2d> inside;
  for (double y = 0; y <= camera.height; y += step_px) {
    for (double x = 0; x <= camera.width; x += step_px) {
      if (cv::pointPolygonTest(hull, cv::Point2f(x, y), false) >= 0) inside.emplace_back(x, y);
    }
  }
  return inside;
}

// Strongly tilted views constrain focal length and principal point (Zhang
// 2000, section 5: the error falls as the angle to the image plane grows).
inline double kMinTiltDeg = 20;
inline double kMaxTiltDeg = 60;

// Views with exact projections plus Gaussian noise of noise_px per axis.
inline std::vector<CalibrationView> SyntheticViews(std::mt19937_64& rng, const Camera& camera,
                                                   const ChessboardSpec& board, int num_views, double noise_px,
                                                   double min_depth, double max_depth,
                                                   std::vector<Rigid3d>* cams_from_target) {
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<CalibrationView> views;
  cams_from_target->clear();
  for (int v = 0; v < num_views; ++v) {
    const Rigid3d pose = RandomBoardPose(rng, camera, board, min_depth, max_depth, kMaxTiltDeg, 8, kMinTiltDeg);
    cams_from_target->push_back(pose);
    CalibrationView view;
    view.name = "view_" + std::to_string(v);
    view.target_points = board.CornerPoints();
    for (const Eigen::Vector3d& X : view.target_points) {
      const Eigen::Vector2d xy = *camera.ImgFromCam(pose * X);
      view.points2D_px.push_back(xy + (noise_px > 0 ? DrawVector2(noise, rng) : Eigen::Vector2d::Zero()));
    }
    views.push_back(view);
  }
  return views;
}

// Rasterizes the chessboard (with a one-square white border) as seen by the
// camera, supersampled `ss` x `ss` per pixel: every sample's ray (through the
// camera's real, distorted model) is intersected with the board plane. Rays
// are computed once per camera and reused for every view.
class BoardRasterizer {
 public:
  BoardRasterizer(const Camera& camera, int ss) : camera_(camera), ss_(ss) {
    rays_.resize(camera.width * camera.height * ss * ss);
    // A stride near the golden ratio of n, coprime with n, spreads the samples.
    const int n = ss * ss;
    stride_ = static_cast<int>(0.618 * n);
    while (std::gcd(stride_, n) != 1) ++stride_;
    size_t i = 0;
    for (uint64_t y = 0; y < camera.height; ++y) {
      for (uint64_t x = 0; x < camera.width; ++x) {
        // N-rooks pattern: n = ss^2 samples with n distinct x and n distinct
        // y offsets, so an edge aligned with the pixel grid is resolved to
        // 1/n px, not 1/ss px as an ordered grid would.
        const int n = ss * ss;
        for (int k = 0; k < n; ++k) {
          rays_[i++] = camera.CamFromImg(Eigen::Vector2d(x + (k + 0.5) / n, y + ((k * stride_) % n + 0.5) / n))
                           .normalized()
                           .cast<float>();
        }
      }
    }
  }

  cv::Mat Render(const ChessboardSpec& board, const Rigid3d& cam_from_target) const {
    return RenderPlane(cam_from_target, [&](double x, double y) {
      // Squares: corner (c, r) of the inner grid is at (c, r) * square; the
      // board spans one square beyond the inner corners, plus a white border
      // of another square.
      const double u = x / board.square + 1, v = y / board.square + 1;
      if (u >= -1 && v >= -1 && u <= board.cols + 2 && v <= board.rows + 2) {
        if (u >= 0 && v >= 0 && u < board.cols + 1 && v < board.rows + 1) {
          return ((int(std::floor(u)) + int(std::floor(v))) % 2 == 0) ? 20 : 235;
        }
        return 255;
      }
      return 90;  // Background: mid grey.
    });
  }

  // A ChArUco board, `texture` being DrawCharucoBoard(board, p) for some p
  // (nearest texel: the square edges fall on texel edges, so they are exact;
  // only the markers' insides are quantized), with a white border one square
  // wide. Inner corner 0 is at the target origin (CharucoSpec).
  cv::Mat Render(const CharucoSpec& board, const cv::Mat& texture, const Rigid3d& cam_from_target) const {
    const double p = static_cast<double>(texture.cols) / board.squares_x;
    return RenderPlane(cam_from_target, [&](double x, double y) {
      const double u = x / board.square + 1, v = y / board.square + 1;
      if (u >= -1 && v >= -1 && u <= board.squares_x + 1 && v <= board.squares_y + 1) {
        if (u >= 0 && v >= 0 && u < board.squares_x && v < board.squares_y) {
          const int col = std::min(texture.cols - 1, static_cast<int>(u * p));
          const int row = std::min(texture.rows - 1, static_cast<int>(v * p));
          return texture.at<uint8_t>(row, col) < 128 ? 20 : 235;
        }
        return 255;
      }
      return 90;
    });
  }

 private:
  // value(x, y) is the grey level at (x, y, 0) of the target plane.
  template <typename Value>
  cv::Mat RenderPlane(const Rigid3d& cam_from_target, const Value& value) const {
    const Rigid3d target_from_cam = cam_from_target.Inverse();
    const Eigen::Matrix3d R = target_from_cam.rotation.toRotationMatrix();
    const Eigen::Vector3d origin = target_from_cam.translation;
    cv::Mat image(camera_.height, camera_.width, CV_8UC1);
    // R * ray and origin + lambda * direction written out in scalars, in
    // the order Eigen 3.4 evaluates them (rows 0 and 1 as packets, left to
    // right; row 2 as a reduction, a0 + (a1 + a2)): the same images to the
    // bit, checked over 10^7 random rays at -O3 and under ASan. Under ASan
    // at -O1 Eigen's small calls are not inlined, and made this loop most of
    // a calibration test's time.
    const double r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2), r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2),
                 r20 = R(2, 0), r21 = R(2, 1), r22 = R(2, 2);
    const Eigen::Vector3f* ray = rays_.data();
    for (uint64_t y = 0; y < camera_.height; ++y) {
      for (uint64_t x = 0; x < camera_.width; ++x) {
        int sum = 0;
        for (int s = 0; s < ss_ * ss_; ++s, ++ray) {
          const double rx = (*ray)[0], ry = (*ray)[1], rz = (*ray)[2];
          const double dz = r20 * rx + (r21 * ry + r22 * rz);
          int sample = 90;  // Background: mid grey.
          if (std::abs(dz) > 1e-12) {
            const double lambda = -origin.z() / dz;
            if (lambda > 0) {
              sample = value(origin.x() + lambda * (r00 * rx + r01 * ry + r02 * rz),
                             origin.y() + lambda * (r10 * rx + r11 * ry + r12 * rz));
            }
          }
          sum += sample;
        }
        image.at<uint8_t>(y, x) = static_cast<uint8_t>(sum / (ss_ * ss_));
      }
    }
    return image;
  }

  Camera camera_;
  int ss_;
  int stride_ = 1;
  std::vector<Eigen::Vector3f> rays_;  // Unit; float halves the memory of a 1280x960 image's rays.
};

}  // namespace mvg::test
