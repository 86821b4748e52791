#include "lib/eval/plots.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "lib/io/png.h"

namespace mvg {
namespace {

constexpr int kWidth = 800, kHeight = 600;
constexpr int kLeft = 80, kRight = 30, kTop = 50, kBottom = 70;

struct Curve {
  std::vector<cv::Point2d> points;  // Data coordinates.
  cv::Scalar color;
  std::string label;
};

std::string Format(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", value);
  return text;
}

// Axes on [0, x_max] x [0, y_max] with 5 ticks each, curves as polylines.
cv::Mat DrawChart(const std::string& title, const std::string& x_label, const std::string& y_label, double x_max,
                  double y_max, const std::vector<Curve>& curves) {
  cv::Mat image(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const double plot_w = kWidth - kLeft - kRight, plot_h = kHeight - kTop - kBottom;
  const auto to_pixel = [&](const cv::Point2d& p) {
    const double x = std::clamp(p.x / x_max, 0.0, 1.0), y = std::clamp(p.y / y_max, 0.0, 1.0);
    return cv::Point(static_cast<int>(std::lround(kLeft + x * plot_w)),
                     static_cast<int>(std::lround(kTop + (1 - y) * plot_h)));
  };
  const cv::Scalar black(0, 0, 0), grid(220, 220, 220);
  for (int k = 0; k <= 5; ++k) {
    const double fx = k / 5.0, fy = k / 5.0;
    const cv::Point vx = to_pixel({fx * x_max, 0}), hy = to_pixel({0, fy * y_max});
    cv::line(image, vx, to_pixel({fx * x_max, y_max}), grid, 1);
    cv::line(image, hy, to_pixel({x_max, fy * y_max}), grid, 1);
    cv::putText(image, Format(fx * x_max), vx + cv::Point(-12, 22), cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                cv::LINE_AA);
    cv::putText(image, Format(fy * y_max), hy + cv::Point(-50, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                cv::LINE_AA);
  }
  cv::rectangle(image, to_pixel({0, y_max}), to_pixel({x_max, 0}), black, 1);
  cv::putText(image, title, cv::Point(kLeft, 30), cv::FONT_HERSHEY_SIMPLEX, 0.6, black, 1, cv::LINE_AA);
  cv::putText(image, x_label, cv::Point(kLeft + static_cast<int>(plot_w / 2) - 80, kHeight - 20),
              cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  cv::putText(image, y_label, cv::Point(5, kTop - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  int legend_y = kTop + 20;
  for (const Curve& curve : curves) {
    std::vector<cv::Point> polyline;
    for (const cv::Point2d& p : curve.points) polyline.push_back(to_pixel(p));
    if (polyline.size() >= 2) cv::polylines(image, polyline, false, curve.color, 2, cv::LINE_AA);
    if (!curve.label.empty()) {
      cv::line(image, cv::Point(kLeft + 20, legend_y - 4), cv::Point(kLeft + 45, legend_y - 4), curve.color, 2);
      cv::putText(image, curve.label, cv::Point(kLeft + 52, legend_y), cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                  cv::LINE_AA);
      legend_y += 20;
    }
  }
  return image;
}

// Step curve of the empirical CDF of `values` on [0, x_max].
Curve CumulativeCurve(std::vector<double> values, double x_max, const cv::Scalar& color, const std::string& label) {
  Curve curve{{{0, 0}}, color, label};
  std::sort(values.begin(), values.end());
  const double n = static_cast<double>(values.size());
  for (size_t k = 0; k < values.size() && values[k] <= x_max; ++k) {
    curve.points.push_back({values[k], k / n});
    curve.points.push_back({values[k], (k + 1) / n});
  }
  curve.points.push_back({x_max, curve.points.back().y});
  return curve;
}

// A round upper bound covering most values: the 90th percentile, at least a
// small positive number, rounded up to 1, 2 or 5 times a power of ten.
double NiceMax(std::vector<double> values, double floor_value) {
  double top = floor_value;
  if (!values.empty()) {
    std::sort(values.begin(), values.end());
    top = std::max(top, values[std::min(values.size() - 1, values.size() * 9 / 10)] * 1.2);
  }
  const double power = std::pow(10.0, std::floor(std::log10(top)));
  for (const double step : {1.0, 2.0, 5.0, 10.0}) {
    if (top <= step * power) return step * power;
  }
  return 10 * power;
}

bool Save(const std::string& path, const cv::Mat& image, std::string* error) {
  return WritePngAtomic(path, image, error);
}

}  // namespace

bool WriteComparisonPlots(const std::string& dir, const Reconstruction& model, const Reconstruction& reference,
                          const ModelComparison& comparison, std::string* error) {
  const cv::Scalar red(40, 40, 220), green(60, 160, 60), blue(200, 90, 30);
  std::vector<double> rotation_errors, center_errors_percent;
  for (const ImageComparison& image : comparison.images) {
    rotation_errors.push_back(image.rotation_error_deg);
    center_errors_percent.push_back(100 * image.center_error_relative);
  }
  const std::string fraction = "fraction of common images";
  const double rotation_max = NiceMax(rotation_errors, 1e-3);
  if (!Save(dir + "/rotation_errors.png",
            DrawChart("Cumulative rotation error (" + std::to_string(comparison.images.size()) + " images)",
                      "rotation error (deg)", fraction, rotation_max, 1,
                      {CumulativeCurve(rotation_errors, rotation_max, blue, "")}),
            error)) {
    return false;
  }
  const double center_max = NiceMax(center_errors_percent, 1e-3);
  if (!Save(dir + "/center_errors.png",
            DrawChart("Cumulative camera centre error", "centre error (% of extent " + Format(comparison.extent) + ")",
                      fraction, center_max, 1, {CumulativeCurve(center_errors_percent, center_max, blue, "")}),
            error)) {
    return false;
  }
  // Recall of pairs at every threshold up to the largest AUC threshold.
  const double auc_max =
      comparison.auc_thresholds_deg.empty()
          ? 10
          : *std::max_element(comparison.auc_thresholds_deg.begin(), comparison.auc_thresholds_deg.end());
  std::string legend = "recall; AUC";
  for (size_t i = 0; i < comparison.auc.size(); ++i) {
    char item[48];
    std::snprintf(item, sizeof(item), " @%g: %.3f", comparison.auc_thresholds_deg[i], comparison.auc[i]);
    legend += item;
  }
  if (!Save(dir + "/auc.png",
            DrawChart("Relative pose recall over " + std::to_string(comparison.num_pairs) + " pairs",
                      "max(rotation, translation direction) error (deg)", "fraction of reference pairs", auc_max, 1,
                      {CumulativeCurve(comparison.pair_errors_deg, auc_max, red, legend)}),
            error)) {
    return false;
  }

  // Top-down: the plane orthogonal to the reference cameras' mean up (-y).
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const ImageComparison& image : comparison.images) {
    up += reference.images.at(image.reference_image_id).cam_from_world.rotation.inverse() * Eigen::Vector3d(0, -1, 0);
  }
  up = up.norm() > 0 ? up.normalized() : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d helper = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = up.cross(helper).normalized(), v = up.cross(u);
  std::vector<Eigen::Vector2d> reference_xy, model_xy;
  Eigen::AlignedBox2d box;
  for (const ImageComparison& image : comparison.images) {
    const Eigen::Vector3d c_ref = reference.images.at(image.reference_image_id).CenterInWorld();
    const Eigen::Vector3d c_model =
        comparison.reference_from_model * model.images.at(image.model_image_id).CenterInWorld();
    reference_xy.emplace_back(u.dot(c_ref), v.dot(c_ref));
    model_xy.emplace_back(u.dot(c_model), v.dot(c_model));
    box.extend(reference_xy.back());
    box.extend(model_xy.back());
  }
  cv::Mat image(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const double span = std::max(box.sizes().maxCoeff(), 1e-12);
  const double pixels = std::min(kWidth - 2.0 * 60, kHeight - 2.0 * 60 - 40) / span;
  const Eigen::Vector2d centre = box.center();
  const auto to_pixel = [&](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::lround(kWidth / 2.0 + (p.x() - centre.x()) * pixels)),
                     static_cast<int>(std::lround(kHeight / 2.0 + 20 - (p.y() - centre.y()) * pixels)));
  };
  for (size_t i = 0; i < reference_xy.size(); ++i) {
    cv::line(image, to_pixel(reference_xy[i]), to_pixel(model_xy[i]), cv::Scalar(160, 160, 160), 1, cv::LINE_AA);
  }
  for (const Eigen::Vector2d& p : reference_xy) cv::circle(image, to_pixel(p), 5, green, 2, cv::LINE_AA);
  for (const Eigen::Vector2d& p : model_xy) cv::circle(image, to_pixel(p), 3, red, cv::FILLED, cv::LINE_AA);
  const cv::Scalar black(0, 0, 0);
  cv::putText(image, std::string("Camera centres from above after ") + AlignmentModeName(comparison.alignment) +
                         " alignment",
              cv::Point(20, 30), cv::FONT_HERSHEY_SIMPLEX, 0.6, black, 1, cv::LINE_AA);
  cv::circle(image, cv::Point(30, 52), 5, green, 2, cv::LINE_AA);
  cv::putText(image, "reference", cv::Point(42, 57), cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  cv::circle(image, cv::Point(140, 52), 3, red, cv::FILLED, cv::LINE_AA);
  cv::putText(image, "model (aligned)", cv::Point(150, 57), cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  // A scale bar of a round length near a fifth of the span.
  const double bar = NiceMax({span / 5}, 1e-12) / 2;
  const cv::Point bar_start(kWidth - 40 - static_cast<int>(std::lround(bar * pixels)), kHeight - 30);
  cv::line(image, bar_start, cv::Point(kWidth - 40, kHeight - 30), black, 2);
  cv::putText(image, Format(bar), bar_start + cv::Point(0, -8), cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
              cv::LINE_AA);
  return Save(dir + "/cameras_topdown.png", image, error);
}

}  // namespace mvg
