// Calibration targets: board geometry and its parsing from flags.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "lib/geometry/rigid3d.h"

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

// The ChArUco cube's face f (see CharucoCubeSpec below) for boards of square
// side `square`: target_from_face's rotation [v_f u_f -n_f], exactly (entries
// 0, +-1), and translation 2 square (u_f + v_f). Header-only: synth's
// builtin:charuco-cube draws the same faces without linking lib/calib.
inline void CharucoCubeFaceAxes(int face, double square, Eigen::Matrix3d* rotation, Eigen::Vector3d* translation) {
  // (u, v, n) cycles through (x, y, z); the face's (x, y, z) is (v, u, -n),
  // a rotation (det [v u -n] = det [u v n] = 1).
  const Eigen::Vector3d u = Eigen::Vector3d::Unit(face), v = Eigen::Vector3d::Unit((face + 1) % 3),
                        n = Eigen::Vector3d::Unit((face + 2) % 3);
  *rotation << v, u, -n;
  *translation = 2 * square * (u + v);
}
// The same as a Rigid3d (throws nothing; face must be 0, 1 or 2).
inline Rigid3d CharucoCubeTargetFromFace(int face, double square) {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  CharucoCubeFaceAxes(face, square, &rotation, &translation);
  return Rigid3d(rotation, translation);
}

// A non-planar target: three mutually perpendicular ChArUco boards, the
// inside of a cube's corner, each a CharucoSpec `face` board with its own
// markers. Face f lies in the target plane n_f = 0 with (u_f, v_f, n_f) =
// (x, y, z), (y, z, x), (z, x, y) for f = 0, 1, 2, seen from the positive
// octant. TargetFromFace(f) maps the face board's frame
// (CharucoSpec's: x right, y down, z into the board) by
//   X_in_target = 2 square (u_f + v_f) + X_face.x v_f + X_face.y u_f - X_face.z n_f,
// so that each board's one-square white margin ends at the shared edges and
// no two faces share a corner. Face f's markers have ids f * face.NumMarkers() +
// (0, 1, ...) (the same layout, offset), its corner k has id
// f * face.NumCorners() + k. The dictionary must hold 3 * face.NumMarkers().
struct CharucoCubeSpec {
  static constexpr int kNumFaces = 3;
  CharucoSpec face;
  int NumCorners() const { return kNumFaces * face.NumCorners(); }
  int NumMarkers() const { return kNumFaces * face.NumMarkers(); }
  // Throws std::invalid_argument unless 0 <= f < 3.
  Rigid3d TargetFromFace(int f) const;
  // Indexed by corner id: face 0's corners, then face 1's, then face 2's;
  // exact (the coordinate n_f of face f's corners is exactly 0).
  std::vector<Eigen::Vector3d> CornerPoints() const;
};

// The target given by --board: one of the three. The one target type of the
// project: mvg-calibrate detects and calibrates with it, and the renderer
// (synth::PlacedTarget) draws it and writes its corner truth, so this file and
// target.cc form their own small library (mvg_target: Eigen only).
struct BoardSpec {
  enum class Kind { kChessboard, kCharuco, kCharucoCube };
  Kind kind = Kind::kChessboard;
  ChessboardSpec chessboard;
  CharucoSpec charuco;  // kCharuco's board; kCharucoCube's face board.
  // kCharucoCube's target, derived from its face board.
  CharucoCubeSpec CharucoCube() const { return CharucoCubeSpec{charuco}; }
  bool IsCharuco() const { return kind != Kind::kChessboard; }
  int NumFaces() const { return kind == Kind::kCharucoCube ? CharucoCubeSpec::kNumFaces : 1; }
  // Inner corners of one board (one face) along its x and y axes.
  int CornerCols() const { return IsCharuco() ? charuco.CornerCols() : chessboard.cols; }
  int CornerRows() const { return IsCharuco() ? charuco.CornerRows() : chessboard.rows; }
  int NumCorners() const { return NumFaces() * CornerCols() * CornerRows(); }
  double Square() const { return IsCharuco() ? charuco.square : chessboard.square; }
  // Face f's board frame in the target frame: the identity for one board,
  // CharucoCubeSpec::TargetFromFace for the cube. Throws unless 0 <= f <
  // NumFaces().
  Rigid3d TargetFromFace(int f) const;
  // "chessboard 12x9 inner corners", "ChArUco 13x10 squares" or "ChArUco
  // cube of 3 faces of 8x6 squares".
  std::string Describe() const;
  // The target points indexed by corner id.
  std::vector<Eigen::Vector3d> CornerPoints() const;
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
// DICT_5X5_250, with at least COLS * ROWS / 2 markers), or
// "charuco-cube:COLSxROWS:SQUARE:MARKER[:DICT]" (a CharucoCubeSpec whose
// faces are that ChArUco board; DICT must hold 3 * (COLS * ROWS / 2) markers).
std::optional<BoardSpec> ParseTargetSpec(const std::string& text, std::string* error);

}  // namespace mvg
