#include "lib/calib/plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "lib/io/png.h"

namespace mvg {
namespace {

// Plots are drawn at most this wide, with the image's aspect ratio.
constexpr int kPlotWidth = 1280;

cv::Scalar ViewColor(size_t view, size_t num_views) {
  // Evenly spaced hues, fixed saturation and value: distinct and printable.
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(static_cast<int>(170.0 * view / std::max<size_t>(1, num_views)), 220, 200));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

void Caption(cv::Mat* canvas, const std::vector<std::string>& lines) {
  int y = 24;
  for (const std::string& line : lines) {
    cv::putText(*canvas, line, cv::Point(12, y), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 3,
                cv::LINE_AA);
    cv::putText(*canvas, line, cv::Point(12, y), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    y += 24;
  }
}

}  // namespace

bool WriteResidualPlot(const std::string& path, const std::vector<CalibrationView>& views,
                       const CalibrationResult& result, std::string* error) {
  const Camera& camera = result.camera;
  const double scale = double(kPlotWidth) / camera.width;
  const int height = std::max(1, static_cast<int>(std::lround(camera.height * scale)));
  cv::Mat canvas(height, kPlotWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::rectangle(canvas, cv::Rect(0, 0, kPlotWidth, height), cv::Scalar(160, 160, 160), 1);
  double max_residual = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    for (size_t k = 0; k < views[v].points2D_px.size(); ++k) {
      if (result.inlier_masks[v][k]) max_residual = std::max(max_residual, result.residuals_px[v][k].norm());
    }
  }
  const double magnification = max_residual > 0 ? 0.04 * camera.width / max_residual : 1.0;
  for (size_t v = 0; v < views.size(); ++v) {
    const cv::Scalar color = ViewColor(v, views.size());
    for (size_t k = 0; k < views[v].points2D_px.size(); ++k) {
      const Eigen::Vector2d& xy = views[v].points2D_px[k];
      const cv::Point2d from(xy.x() * scale, xy.y() * scale);
      if (!result.inlier_masks[v][k]) {
        cv::drawMarker(canvas, from, cv::Scalar(0, 0, 255), cv::MARKER_TILTED_CROSS, 12, 2);
        continue;
      }
      const Eigen::Vector2d to_xy = xy + magnification * result.residuals_px[v][k];
      cv::arrowedLine(canvas, from, cv::Point2d(to_xy.x() * scale, to_xy.y() * scale), color, 1, cv::LINE_AA, 0, 0.3);
      cv::circle(canvas, from, 1, color, -1);
    }
  }
  char line1[160], line2[160];
  std::snprintf(line1, sizeof(line1), "%s residuals, magnified %.0fx; RMS %.4f px over %zu corners, %zu views",
                camera.ModelName().c_str(), magnification, result.rms_px, result.num_inliers, views.size());
  std::snprintf(line2, sizeof(line2), "one colour per view; %zu rejected corners as red crosses",
                result.rejected.size());
  Caption(&canvas, {line1, line2});
  return WritePngAtomic(path, canvas, error);
}

bool WriteDistortionPlot(const std::string& path, const Camera& camera, std::string* error) {
  const double scale = double(kPlotWidth) / camera.width;
  const int height = std::max(1, static_cast<int>(std::lround(camera.height * scale)));
  const Eigen::Matrix3d K = camera.CalibrationMatrix();
  // Displacement magnitude per plot pixel.
  cv::Mat magnitude(height, kPlotWidth, CV_32F);
  double max_displacement = 0;
  auto displacement = [&](const Eigen::Vector2d& xy) -> Eigen::Vector2d {
    const Eigen::Vector3d ray = camera.CamFromImg(xy);
    if (!(ray.z() > 1e-9)) return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
    const Eigen::Vector3d pinhole = K * (ray / ray.z());
    return xy - pinhole.head<2>();
  };
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < kPlotWidth; ++x) {
      const Eigen::Vector2d d = displacement(Eigen::Vector2d((x + 0.5) / scale, (y + 0.5) / scale));
      const double m = d.allFinite() ? d.norm() : 0;
      magnitude.at<float>(y, x) = static_cast<float>(m);
      max_displacement = std::max(max_displacement, m);
    }
  }
  cv::Mat normalized, heat;
  magnitude.convertTo(normalized, CV_8U, max_displacement > 0 ? 255.0 / max_displacement : 0);
  cv::applyColorMap(normalized, heat, cv::COLORMAP_VIRIDIS);
  // Contours at about five round levels (1, 2 or 5 times a power of ten).
  double step = 0;
  if (max_displacement > 0) {
    const double raw = max_displacement / 5;
    const double power = std::pow(10.0, std::floor(std::log10(raw)));
    const double mantissa = raw / power;
    step = power * (mantissa < 2 ? 1 : mantissa < 5 ? 2 : 5);
  }
  if (step > 0) {
    for (double level = step; level < max_displacement; level += step) {
      cv::Mat mask = magnitude >= level;
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(mask, contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
      cv::drawContours(heat, contours, -1, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      if (!contours.empty() && !contours.front().empty()) {
        char label[32];
        std::snprintf(label, sizeof(label), "%.3g px", level);
        const cv::Point at = contours.front()[contours.front().size() / 2];
        cv::putText(heat, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      }
    }
  }
  // Arrows on a coarse grid; magnified only if the field is too small to see,
  // but not a field under a thousandth of a pixel (no distortion to speak of:
  // magnified it would be rounding noise, by a factor past any int).
  const int grid = 16;
  const double grid_step_px = double(camera.width) / grid;
  const double magnification = max_displacement >= 1e-3 && max_displacement < 0.3 * grid_step_px
                                   ? std::max(1.0, std::floor(0.8 * grid_step_px / max_displacement))
                                   : 1.0;
  for (int gy = 0; gy <= grid * int(camera.height) / int(camera.width); ++gy) {
    for (int gx = 0; gx <= grid; ++gx) {
      const Eigen::Vector2d xy(std::min<double>(gx * grid_step_px, camera.width),
                               std::min<double>(gy * grid_step_px, camera.height));
      const Eigen::Vector2d d = displacement(xy);
      if (!d.allFinite()) continue;
      const Eigen::Vector2d from = xy - magnification * d;
      cv::arrowedLine(heat, cv::Point2d(from.x() * scale, from.y() * scale), cv::Point2d(xy.x() * scale, xy.y() * scale),
                      cv::Scalar(255, 255, 255), 1, cv::LINE_AA, 0, 0.25);
    }
  }
  char line1[160], line2[160], magnified[48] = " (true length)";
  if (magnification > 1) std::snprintf(magnified, sizeof(magnified), ", magnified %.0fx", magnification);
  std::snprintf(line1, sizeof(line1), "%s distortion: pixel displacement from the pinhole image, max %.2f px",
                camera.ModelName().c_str(), max_displacement);
  std::snprintf(line2, sizeof(line2), "arrows from pinhole to distorted position%s", magnified);
  Caption(&heat, {line1, line2});
  return WritePngAtomic(path, heat, error);
}

}  // namespace mvg
