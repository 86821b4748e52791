// Calibration targets: board geometry and its parsing from flags.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace mvg {

// A chessboard with cols x rows INNER corners (OpenCV's patternSize) and
// square side `square` (metres). Corner k = r * cols + c sits at
// (c * square, r * square, 0) in the target frame, in OpenCV's row-major order.
struct ChessboardSpec {
  int cols = 0;
  int rows = 0;
  double square = 0;
  int NumCorners() const { return cols * rows; }
  std::vector<Eigen::Vector3d> CornerPoints() const;
};

// Parses "chessboard:COLSxROWS:SQUARE" (e.g. "chessboard:9x6:0.025"); on
// failure returns nullopt with the reason in `error`.
std::optional<ChessboardSpec> ParseBoardSpec(const std::string& text, std::string* error);

}  // namespace mvg
