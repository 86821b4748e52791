// Synthetic calibration data with exact truth: board poses that keep every
// corner in view, their exact projections, and rasterized images.
#pragma once

#include <opencv2/core.hpp>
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
                               double min_depth, double max_depth, double max_tilt_deg, double margin_px = 8) {
  const Eigen::Vector3d board_center((board.cols - 1) * board.square / 2, (board.rows - 1) * board.square / 2, 0);
  const std::vector<Eigen::Vector3d> corners = board.CornerPoints();
  for (int attempt = 0; attempt < 100000; ++attempt) {
    const Eigen::Vector2d center_px(Uniform(rng, 0, camera.width), Uniform(rng, 0, camera.height));
    const Eigen::Vector3d ray = camera.CamFromImg(center_px).normalized();
    if (ray.z() < 0.2) continue;
    const double depth = Uniform(rng, min_depth, max_depth);
    // Target z along the ray, then tilt and spin.
    const Eigen::Quaterniond facing = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray);
    const Eigen::Vector3d tilt_axis(Uniform(rng, -1, 1), Uniform(rng, -1, 1), 0);
    const Eigen::Quaterniond tilt(Eigen::AngleAxisd(DegToRad(Uniform(rng, 10, max_tilt_deg)), tilt_axis.normalized()));
    const Eigen::Quaterniond spin(Eigen::AngleAxisd(Uniform(rng, -0.5, 0.5), Eigen::Vector3d::UnitZ()));
    const Eigen::Quaterniond rotation = (facing * tilt * spin).normalized();
    const Rigid3d cam_from_target(rotation, depth * ray - rotation * board_center);
    bool inside = true;
    for (const Eigen::Vector3d& X : corners) {
      const Eigen::Vector3d in_cam = cam_from_target * X;
      const auto xy = camera.ImgFromCam(in_cam);
      if (!xy || in_cam.z() <= 0 || xy->x() < margin_px || xy->y() < margin_px ||
          xy->x() > camera.width - margin_px || xy->y() > camera.height - margin_px) {
        inside = false;
        break;
      }
    }
    if (inside) return cam_from_target;
  }
  ADD_FAILURE() << "no board pose fits the image";
  return Rigid3d();
}

// Views with exact projections plus Gaussian noise of noise_px per axis.
inline std::vector<CalibrationView> SyntheticViews(std::mt19937_64& rng, const Camera& camera,
                                                   const ChessboardSpec& board, int num_views, double noise_px,
                                                   double min_depth, double max_depth,
                                                   std::vector<Rigid3d>* cams_from_target) {
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<CalibrationView> views;
  cams_from_target->clear();
  for (int v = 0; v < num_views; ++v) {
    const Rigid3d pose = RandomBoardPose(rng, camera, board, min_depth, max_depth, 50);
    cams_from_target->push_back(pose);
    CalibrationView view;
    view.name = "view_" + std::to_string(v);
    view.target_points = board.CornerPoints();
    for (const Eigen::Vector3d& X : view.target_points) {
      const Eigen::Vector2d xy = *camera.ImgFromCam(pose * X);
      view.points2D_px.push_back(xy + (noise_px > 0 ? Eigen::Vector2d(noise(rng), noise(rng)) : Eigen::Vector2d::Zero()));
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
    size_t i = 0;
    for (uint64_t y = 0; y < camera.height; ++y) {
      for (uint64_t x = 0; x < camera.width; ++x) {
        for (int sy = 0; sy < ss; ++sy) {
          for (int sx = 0; sx < ss; ++sx) {
            rays_[i++] = camera.CamFromImg(Eigen::Vector2d(x + (sx + 0.5) / ss, y + (sy + 0.5) / ss));
          }
        }
      }
    }
  }

  cv::Mat Render(const ChessboardSpec& board, const Rigid3d& cam_from_target) const {
    const Rigid3d target_from_cam = cam_from_target.Inverse();
    const Eigen::Matrix3d R = target_from_cam.rotation.toRotationMatrix();
    const Eigen::Vector3d origin = target_from_cam.translation;
    cv::Mat image(camera_.height, camera_.width, CV_8UC1);
    size_t i = 0;
    for (uint64_t y = 0; y < camera_.height; ++y) {
      for (uint64_t x = 0; x < camera_.width; ++x) {
        int sum = 0;
        for (int s = 0; s < ss_ * ss_; ++s) {
          const Eigen::Vector3d direction = R * rays_[i++];
          int value = 90;  // Background: mid grey.
          if (std::abs(direction.z()) > 1e-12) {
            const double lambda = -origin.z() / direction.z();
            if (lambda > 0) {
              const Eigen::Vector3d X = origin + lambda * direction;
              // Squares: corner (c, r) of the inner grid is at (c, r) * square;
              // the board spans one square beyond the inner corners, plus a
              // white border of another square.
              const double u = X.x() / board.square + 1, v = X.y() / board.square + 1;
              if (u >= -1 && v >= -1 && u <= board.cols + 2 && v <= board.rows + 2) {
                value = 255;
                if (u >= 0 && v >= 0 && u < board.cols + 1 && v < board.rows + 1) {
                  value = ((int(std::floor(u)) + int(std::floor(v))) % 2 == 0) ? 20 : 235;
                }
              }
            }
          }
          sum += value;
        }
        image.at<uint8_t>(y, x) = static_cast<uint8_t>(sum / (ss_ * ss_));
      }
    }
    return image;
  }

 private:
  Camera camera_;
  int ss_;
  std::vector<Eigen::Vector3d> rays_;
};

}  // namespace mvg::test
