#include "lib/calib/target.h"

#include <cmath>
#include <cstdlib>

namespace mvg {

std::vector<Eigen::Vector3d> ChessboardSpec::CornerPoints() const {
  std::vector<Eigen::Vector3d> points;
  points.reserve(NumCorners());
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) points.emplace_back(c * square, r * square, 0.0);
  }
  return points;
}

std::optional<ChessboardSpec> ParseBoardSpec(const std::string& text, std::string* error) {
  const std::string usage = "expected chessboard:COLSxROWS:SQUARE (inner corners, square in metres), got '" +
                            text + "'";
  const std::string prefix = "chessboard:";
  if (text.compare(0, prefix.size(), prefix) != 0) {
    *error = usage;
    return std::nullopt;
  }
  const std::string rest = text.substr(prefix.size());
  const size_t x = rest.find('x');
  const size_t colon = rest.find(':');
  if (x == std::string::npos || colon == std::string::npos || colon < x) {
    *error = usage;
    return std::nullopt;
  }
  ChessboardSpec spec;
  char* end = nullptr;
  const std::string cols = rest.substr(0, x), rows = rest.substr(x + 1, colon - x - 1),
                    square = rest.substr(colon + 1);
  spec.cols = static_cast<int>(std::strtol(cols.c_str(), &end, 10));
  if (cols.empty() || *end) { *error = usage; return std::nullopt; }
  spec.rows = static_cast<int>(std::strtol(rows.c_str(), &end, 10));
  if (rows.empty() || *end) { *error = usage; return std::nullopt; }
  spec.square = std::strtod(square.c_str(), &end);
  if (square.empty() || *end) { *error = usage; return std::nullopt; }
  if (spec.cols < 2 || spec.rows < 2) {
    *error = "a chessboard needs at least 2x2 inner corners, got " + cols + "x" + rows;
    return std::nullopt;
  }
  if (!(spec.square > 0) || !std::isfinite(spec.square)) {
    *error = "square size must be positive, got " + square;
    return std::nullopt;
  }
  return spec;
}

}  // namespace mvg
