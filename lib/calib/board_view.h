// Which calibration views are accepted: the board detected in an image and
// the rules that make a view usable for calibration (enough corners, not on
// one line; for the ChArUco cube, on two faces at least).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lib/calib/target.h"

namespace mvg {

struct BoardView {
  bool found = false;  // Usable for calibration.
  std::vector<Eigen::Vector2d> corners_px;  // COLMAP pixel convention.
  std::vector<int> corner_ids;  // Into board.CornerPoints().
  std::string reason;  // Why not usable, when !found.
};

// Detects `board` in a grey image and decides whether the view is usable:
// a chessboard must be complete; ChArUco needs 4 corners (Zhang's
// homography) not all on one line; the ChArUco cube 6 corners (DLT) not all
// on one plane. Never throws on image data: an image OpenCV cannot process
// (too small, for example) is not usable, with OpenCV's message as the reason.
BoardView DetectBoardView(const cv::Mat& image, const BoardSpec& board);

}  // namespace mvg
