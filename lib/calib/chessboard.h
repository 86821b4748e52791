// Chessboard corner detection (OpenCV), in COLMAP's pixel convention.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "lib/calib/target.h"

namespace mvg {

// The image as 8-bit grey (from grey, BGR or BGRA, 8 or 16 bits).
cv::Mat ToGray8(const cv::Mat& image);

// Finds the board's inner corners with cv::findChessboardCornersSB (falling
// back to cv::findChessboardCorners), refines them with cv::cornerSubPix in a
// window a third of the smallest square spacing, and returns them in
// ChessboardSpec::CornerPoints() order, converted from OpenCV's pixel centres
// (first pixel at (0, 0)) to COLMAP's (first pixel at (0.5, 0.5)).
// The order is made stable across views: of the two orders OpenCV may give a
// board (the second is the first rotated by 180 degrees), the one whose
// first corner is nearer the image's top-left is kept.
// Returns false when the board is not found completely.
bool DetectChessboard(const cv::Mat& image, const ChessboardSpec& spec,
                      std::vector<Eigen::Vector2d>* corners_px);

}  // namespace mvg
