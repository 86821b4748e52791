#include "lib/calib/chessboard.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace mvg {

cv::Mat ToGray8(const cv::Mat& image) {
  cv::Mat gray;
  if (image.channels() == 1) {
    gray = image;
  } else if (image.channels() == 4) {
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  } else {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  }
  if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U, gray.depth() == CV_16U ? 1.0 / 257 : 1.0);
  return gray;
}

bool DetectChessboard(const cv::Mat& image, const ChessboardSpec& spec,
                      std::vector<Eigen::Vector2d>* corners_px) {
  corners_px->clear();
  if (image.empty()) return false;
  const cv::Mat gray = ToGray8(image);
  const cv::Size pattern(spec.cols, spec.rows);
  std::vector<cv::Point2f> corners;
  // The exhaustive search is several times slower; try it only when the
  // default one fails.
  bool found = cv::findChessboardCornersSB(gray, pattern, corners,
                                           cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY);
  if (!found) {
    found = cv::findChessboardCornersSB(
        gray, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  }
  if (!found) {
    found = cv::findChessboardCorners(gray, pattern, corners,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  }
  if (!found || static_cast<int>(corners.size()) != spec.NumCorners()) return false;
  // findChessboardCornersSB alone is off by 0.1-0.2 px on small squares;
  // cornerSubPix (gradient orthogonality in a window a third of a square
  // wide) brings it to about 0.05 px on anti-aliased renders.
  double spacing = 1e9;
  for (int r = 0; r < spec.rows; ++r) {
    for (int c = 0; c + 1 < spec.cols; ++c) {
      const cv::Point2f d = corners[r * spec.cols + c + 1] - corners[r * spec.cols + c];
      spacing = std::min(spacing, std::hypot(double(d.x), double(d.y)));
    }
  }
  const int half_window = std::max(2, std::min(10, static_cast<int>(spacing / 3)));
  cv::cornerSubPix(gray, corners, cv::Size(half_window, half_window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-5));
  if (corners.front().x + corners.front().y > corners.back().x + corners.back().y) {
    std::reverse(corners.begin(), corners.end());
  }
  corners_px->reserve(corners.size());
  for (const cv::Point2f& c : corners) corners_px->emplace_back(c.x + 0.5, c.y + 0.5);
  return true;
}

}  // namespace mvg
