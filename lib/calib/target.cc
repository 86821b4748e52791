#include "lib/calib/target.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace mvg {
namespace {

// OpenCV's PREDEFINED_DICTIONARY_NAME, in enum order, with the number of
// markers each holds.
struct DictionaryInfo {
  const char* name;
  int size;
};
constexpr DictionaryInfo kDictionaries[] = {
    {"DICT_4X4_50", 50},     {"DICT_4X4_100", 100},   {"DICT_4X4_250", 250},   {"DICT_4X4_1000", 1000},
    {"DICT_5X5_50", 50},     {"DICT_5X5_100", 100},   {"DICT_5X5_250", 250},   {"DICT_5X5_1000", 1000},
    {"DICT_6X6_50", 50},     {"DICT_6X6_100", 100},   {"DICT_6X6_250", 250},   {"DICT_6X6_1000", 1000},
    {"DICT_7X7_50", 50},     {"DICT_7X7_100", 100},   {"DICT_7X7_250", 250},   {"DICT_7X7_1000", 1000},
    {"DICT_ARUCO_ORIGINAL", 1024}, {"DICT_APRILTAG_16h5", 30}, {"DICT_APRILTAG_25h9", 35},
    {"DICT_APRILTAG_36h10", 2320}, {"DICT_APRILTAG_36h11", 587}};

std::string Upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::toupper(c); });
  return s;
}

// Refuses values outside int (4294967297 columns used to wrap to 1).
bool ParseInt(const std::string& text, int* value) {
  char* end = nullptr;
  errno = 0;
  const long parsed = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end || errno == ERANGE || parsed < INT_MIN || parsed > INT_MAX) return false;
  *value = static_cast<int>(parsed);
  return true;
}

// Boards beyond this many corners or squares per side are refused: no
// detector finds them, and a 3000x3000 board ran out of memory (#16).
constexpr int kMaxBoardSide = 200;
constexpr double kMaxSquare = 100;  // metres

bool ParseDouble(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && !*end;
}

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> fields;
  size_t start = 0;
  for (;;) {
    const size_t at = text.find(separator, start);
    fields.push_back(text.substr(start, at == std::string::npos ? std::string::npos : at - start));
    if (at == std::string::npos) return fields;
    start = at + 1;
  }
}

constexpr const char* kCharucoUsage =
    "charuco:COLSxROWS:SQUARE:MARKER[:DICT] (squares, as cv::aruco::CharucoBoard::create counts them; "
    "sides in metres)";
constexpr const char* kCharucoCubeUsage =
    "charuco-cube:COLSxROWS:SQUARE:MARKER[:DICT] (squares of each of the 3 faces; sides in metres)";

}  // namespace

std::vector<Eigen::Vector3d> ChessboardSpec::CornerPoints() const {
  std::vector<Eigen::Vector3d> points;
  points.reserve(NumCorners());
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) points.emplace_back(c * square, r * square, 0.0);
  }
  return points;
}

std::vector<Eigen::Vector3d> CharucoSpec::CornerPoints() const {
  std::vector<Eigen::Vector3d> points;
  points.reserve(NumCorners());
  for (int j = 0; j < CornerRows(); ++j) {
    for (int i = 0; i < CornerCols(); ++i) points.emplace_back(i * square, j * square, 0.0);
  }
  return points;
}

Rigid3d CharucoCubeSpec::TargetFromFace(int f) const {
  if (f < 0 || f >= kNumFaces) throw std::invalid_argument("CharucoCubeSpec: no face " + std::to_string(f));
  return CharucoCubeTargetFromFace(f, face.square);
}

std::vector<Eigen::Vector3d> CharucoCubeSpec::CornerPoints() const {
  std::vector<Eigen::Vector3d> points;
  points.reserve(NumCorners());
  const std::vector<Eigen::Vector3d> face_points = face.CornerPoints();
  for (int f = 0; f < kNumFaces; ++f) {
    // The matrix, not the quaternion: the points stay exactly on their planes.
    Eigen::Matrix3d rotation;
    Eigen::Vector3d translation;
    CharucoCubeFaceAxes(f, face.square, &rotation, &translation);
    for (const Eigen::Vector3d& point_in_face : face_points) points.push_back(rotation * point_in_face + translation);
  }
  return points;
}

Rigid3d BoardSpec::TargetFromFace(int f) const {
  if (kind == Kind::kCharucoCube) return CharucoCube().TargetFromFace(f);
  if (f != 0) throw std::invalid_argument("BoardSpec: a single board has no face " + std::to_string(f));
  return Rigid3d();
}

std::vector<Eigen::Vector3d> BoardSpec::CornerPoints() const {
  switch (kind) {
    case Kind::kChessboard: return chessboard.CornerPoints();
    case Kind::kCharuco: return charuco.CornerPoints();
    case Kind::kCharucoCube: return CharucoCube().CornerPoints();
  }
  return {};
}

std::string BoardSpec::Describe() const {
  if (kind == Kind::kCharucoCube) {
    return "ChArUco cube of 3 faces of " + std::to_string(charuco.squares_x) + "x" +
           std::to_string(charuco.squares_y) + " squares (" + charuco.dictionary_name + ")";
  }
  if (kind == Kind::kChessboard) {
    return "chessboard of " + std::to_string(chessboard.cols) + "x" + std::to_string(chessboard.rows) +
           " inner corners";
  }
  return "ChArUco board of " + std::to_string(charuco.squares_x) + "x" + std::to_string(charuco.squares_y) +
         " squares (" + charuco.dictionary_name + ")";
}

std::optional<int> CharucoDictionaryFromName(const std::string& name, std::string* canonical_name) {
  std::string upper = Upper(name);
  if (upper.compare(0, 5, "DICT_") != 0) upper = "DICT_" + upper;
  for (int i = 0; i < static_cast<int>(std::size(kDictionaries)); ++i) {
    if (Upper(kDictionaries[i].name) == upper) {
      if (canonical_name) *canonical_name = kDictionaries[i].name;
      return i;
    }
  }
  return std::nullopt;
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
  const std::string cols = rest.substr(0, x), rows = rest.substr(x + 1, colon - x - 1),
                    square = rest.substr(colon + 1);
  if (!ParseInt(cols, &spec.cols) || !ParseInt(rows, &spec.rows) || !ParseDouble(square, &spec.square)) {
    *error = usage;
    return std::nullopt;
  }
  if (spec.cols < 2 || spec.rows < 2) {
    *error = "a chessboard needs at least 2x2 inner corners, got " + cols + "x" + rows;
    return std::nullopt;
  }
  if (spec.cols > kMaxBoardSide || spec.rows > kMaxBoardSide) {
    *error = "a chessboard has at most " + std::to_string(kMaxBoardSide) + "x" + std::to_string(kMaxBoardSide) +
             " inner corners, got " + cols + "x" + rows;
    return std::nullopt;
  }
  if (!(spec.square > 0) || !(spec.square <= kMaxSquare)) {
    *error = "square size must be positive and at most 100 (metres), got " + square;
    return std::nullopt;
  }
  return spec;
}

std::optional<BoardSpec> ParseTargetSpec(const std::string& text, std::string* error) {
  BoardSpec board;
  const bool cube = text.compare(0, 13, "charuco-cube:") == 0;
  if (!cube && text.compare(0, 8, "charuco:") != 0) {
    if (text.compare(0, 11, "chessboard:") != 0) {
      *error = "expected chessboard:COLSxROWS:SQUARE (inner corners, square in metres), " +
               std::string(kCharucoUsage) + " or " + kCharucoCubeUsage + ", got '" + text + "'";
      return std::nullopt;
    }
    const auto chessboard = ParseBoardSpec(text, error);
    if (!chessboard) return std::nullopt;
    board.chessboard = *chessboard;
    return board;
  }
  board.kind = cube ? BoardSpec::Kind::kCharucoCube : BoardSpec::Kind::kCharuco;
  CharucoSpec& spec = board.charuco;
  const std::string usage = "expected " + std::string(cube ? kCharucoCubeUsage : kCharucoUsage) + ", got '" + text + "'";
  const std::vector<std::string> fields = Split(text.substr(cube ? 13 : 8), ':');
  if (fields.size() < 3 || fields.size() > 4) {
    *error = usage;
    return std::nullopt;
  }
  const std::vector<std::string> size = Split(fields[0], 'x');
  if (size.size() != 2 || !ParseInt(size[0], &spec.squares_x) || !ParseInt(size[1], &spec.squares_y) ||
      !ParseDouble(fields[1], &spec.square) || !ParseDouble(fields[2], &spec.marker)) {
    *error = usage;
    return std::nullopt;
  }
  if (spec.squares_x < 3 || spec.squares_y < 3) {
    *error = "a ChArUco board needs at least 3x3 squares (COLS, ROWS count squares), got " + fields[0];
    return std::nullopt;
  }
  if (spec.squares_x > kMaxBoardSide || spec.squares_y > kMaxBoardSide) {
    *error = "a ChArUco board has at most " + std::to_string(kMaxBoardSide) + "x" + std::to_string(kMaxBoardSide) +
             " squares, got " + fields[0];
    return std::nullopt;
  }
  if (!(spec.square > 0) || !(spec.square <= kMaxSquare)) {
    *error = "square size must be positive and at most 100 (metres), got " + fields[1];
    return std::nullopt;
  }
  if (!(spec.marker > 0) || !(spec.marker < spec.square)) {
    *error = "marker size must be positive and smaller than the square (" + fields[1] + "), got " + fields[2];
    return std::nullopt;
  }
  const std::string dictionary = fields.size() == 4 ? fields[3] : kDefaultCharucoDictionary;
  const auto id = CharucoDictionaryFromName(dictionary, &spec.dictionary_name);
  if (!id) {
    *error = "unknown ArUco dictionary '" + dictionary + "' (e.g. DICT_4X4_50, DICT_5X5_250, DICT_6X6_1000, "
             "DICT_ARUCO_ORIGINAL, DICT_APRILTAG_36h11)";
    return std::nullopt;
  }
  spec.dictionary = *id;
  const int faces = cube ? CharucoCubeSpec::kNumFaces : 1;
  if (faces * spec.NumMarkers() > kDictionaries[*id].size) {
    *error = (cube ? "a ChArUco cube of 3 " + fields[0] + " faces" : "a " + fields[0] + " ChArUco board") +
             " needs " + std::to_string(faces * spec.NumMarkers()) + " markers, " + spec.dictionary_name + " has " +
             std::to_string(kDictionaries[*id].size);
    return std::nullopt;
  }
  return board;
}

}  // namespace mvg
