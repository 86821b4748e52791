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

// A ChArUco board (OpenCV 4.6's cv::aruco::CharucoBoard::create(squares_x,
// squares_y, square, marker, dictionary)): squares_x x squares_y SQUARES,
// which is (squares_x - 1) x (squares_y - 1) inner corners. The top-left
// square (as printed) is black; every white square holds a marker of side
// `marker`, ids 0, 1, ... row by row from the top. ChArUco corner id
// k = j * (squares_x - 1) + i is the inner corner (i, j), at
// (i * square, j * square, 0) in the target frame: x right and y down on the
// printed board, z into it, origin at corner 0 (OpenCV's chessboardCorners
// minus (square, square), so that the frame is the chessboard's).
struct CharucoSpec {
  int squares_x = 0;
  int squares_y = 0;
  double square = 0;
  double marker = 0;
  int dictionary = 0;            // cv::aruco::PREDEFINED_DICTIONARY_NAME value.
  std::string dictionary_name;   // E.g. "DICT_5X5_250".
  int CornerCols() const { return squares_x - 1; }
  int CornerRows() const { return squares_y - 1; }
  int NumCorners() const { return CornerCols() * CornerRows(); }
  int NumMarkers() const { return squares_x * squares_y / 2; }
  // Indexed by ChArUco corner id.
  std::vector<Eigen::Vector3d> CornerPoints() const;
};

// The target given by --board: one of the two.
struct BoardSpec {
  enum class Kind { kChessboard, kCharuco };
  Kind kind = Kind::kChessboard;
  ChessboardSpec chessboard;
  CharucoSpec charuco;
  // "chessboard 12x9 inner corners" or "ChArUco 13x10 squares".
  std::string Describe() const;
};

// The dictionaries a ChArUco board may use, by OpenCV's names without and
// with the DICT_ prefix ("5X5_250", "DICT_5X5_250", case-insensitive);
// nullopt when unknown.
std::optional<int> CharucoDictionaryFromName(const std::string& name, std::string* canonical_name);

// The default ChArUco dictionary: DICT_5X5_250 (minimum Hamming distance 6).
inline constexpr const char* kDefaultCharucoDictionary = "DICT_5X5_250";

// Parses "chessboard:COLSxROWS:SQUARE" (e.g. "chessboard:9x6:0.025"); on
// failure returns nullopt with the reason in `error`.
std::optional<ChessboardSpec> ParseBoardSpec(const std::string& text, std::string* error);

// Parses either "chessboard:COLSxROWS:SQUARE" (COLS, ROWS inner corners) or
// "charuco:COLSxROWS:SQUARE:MARKER[:DICT]" (COLS, ROWS squares, as
// CharucoBoard::create counts them; SQUARE and MARKER sides in metres,
// MARKER < SQUARE; DICT an OpenCV predefined dictionary, default
// DICT_5X5_250, with at least COLS * ROWS / 2 markers).
std::optional<BoardSpec> ParseTargetSpec(const std::string& text, std::string* error);

}  // namespace mvg
