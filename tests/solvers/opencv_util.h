// Conversions for the OpenCV cross-checks (tests only).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

namespace mvg::test {

inline std::vector<cv::Point2d> ToCv(const std::vector<Eigen::Vector2d>& points) {
  std::vector<cv::Point2d> out;
  for (const auto& p : points) out.emplace_back(p.x(), p.y());
  return out;
}
inline std::vector<cv::Point3d> ToCv(const std::vector<Eigen::Vector3d>& points) {
  std::vector<cv::Point3d> out;
  for (const auto& p : points) out.emplace_back(p.x(), p.y(), p.z());
  return out;
}
template <int R, int C>
Eigen::Matrix<double, R, C> FromCv(const cv::Mat& m, int row0 = 0) {
  Eigen::Matrix<double, R, C> out;
  cv::Mat d;
  m.convertTo(d, CV_64F);
  for (int r = 0; r < R; ++r) {
    for (int c = 0; c < C; ++c) out(r, c) = d.at<double>(row0 + r, c);
  }
  return out;
}
inline cv::Mat ToCvMat(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

}  // namespace mvg::test
