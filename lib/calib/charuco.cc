#include "lib/calib/charuco.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

#include "lib/calib/chessboard.h"

namespace mvg {
namespace {

// The board of `spec` with marker ids first_marker_id, first_marker_id + 1,
// ... (CharucoBoard::create numbers them from 0; detection, interpolation and
// drawing all go through board->ids, so offsetting them moves the whole board
// to another range of the dictionary).
cv::Ptr<cv::aruco::CharucoBoard> MakeBoard(const CharucoSpec& spec, int first_marker_id = 0) {
  cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      spec.squares_x, spec.squares_y, static_cast<float>(spec.square), static_cast<float>(spec.marker),
      cv::aruco::getPredefinedDictionary(spec.dictionary));
  for (int& id : board->ids) id += first_marker_id;
  return board;
}

struct Markers {
  std::vector<std::vector<cv::Point2f>> corners, rejected;
  std::vector<int> ids;
};

// cv::aruco::detectMarkers over the whole dictionary; false when none found.
bool FindMarkers(const cv::Mat& gray, const cv::Ptr<cv::aruco::Dictionary>& dictionary, Markers* markers) {
  const cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  // Marker corners only seed the interpolation; the ChArUco corners are
  // refined below.
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
  cv::aruco::detectMarkers(gray, dictionary, markers->corners, markers->ids, params, markers->rejected);
  return !markers->ids.empty();
}

// interpolateCornersCharuco stops cornerSubPix at 0.1 px, in windows that
// must stay clear of the markers. The corners are refined again on a copy
// whose markers are painted over with the paper's white (each detected quad
// scaled by 1.12 about its centre, well inside the white square it sits in),
// so that around every corner the image is a plain chessboard and the window
// can be a third of the square spacing, as for chessboards.
cv::Mat PaintOverMarkers(const cv::Mat& gray, const std::vector<std::vector<cv::Point2f>>& marker_corners) {
  cv::Mat clean = gray.clone();
  for (const auto& marker : marker_corners) {
    cv::Point2f center(0, 0);
    for (const cv::Point2f& p : marker) center += 0.25f * p;
    std::vector<cv::Point> grown;
    for (const cv::Point2f& p : marker) grown.emplace_back(cv::Point(cvRound(center.x + 1.12f * (p.x - center.x)),
                                                                      cvRound(center.y + 1.12f * (p.y - center.y))));
    // The paper's white: the brightest tenth of the marker's bounding box
    // (its white bits and the square around it).
    const cv::Rect box = cv::boundingRect(grown) & cv::Rect(0, 0, gray.cols, gray.rows);
    if (box.area() == 0) continue;
    const cv::Mat roi = gray(box);
    std::vector<uint8_t> values(roi.begin<uint8_t>(), roi.end<uint8_t>());
    std::nth_element(values.begin(), values.begin() + values.size() * 9 / 10, values.end());
    cv::fillConvexPoly(clean, grown, cv::Scalar(values[values.size() * 9 / 10]), cv::LINE_8);
  }
  return clean;
}

// The corners of one board from the markers found in the image: (board
// corner id + first_corner_id, COLMAP pixel) pairs appended to `refined`.
void InterpolateAndRefineCorners(const cv::Mat& gray, const cv::Mat& clean, const cv::Ptr<cv::aruco::CharucoBoard>& board,
                                 const CharucoSpec& spec, const Markers& markers, int first_corner_id,
                                 std::vector<std::pair<int, Eigen::Vector2d>>* refined) {
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(markers.corners, markers.ids, gray, board, corners, ids, cv::noArray(),
                                       cv::noArray(), /*minMarkers=*/2);
  const double square_per_marker = spec.square / spec.marker;
  for (size_t k = 0; k < corners.size(); ++k) {
    // The projected square spacing: the nearest other corner, or for a
    // lone corner the side of the nearest marker scaled to a square.
    double spacing = std::numeric_limits<double>::infinity();
    for (size_t l = 0; l < corners.size(); ++l) {
      if (l != k) spacing = std::min(spacing, double(cv::norm(corners[l] - corners[k])));
    }
    if (!std::isfinite(spacing)) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const auto& marker : markers.corners) {
        for (const cv::Point2f& p : marker) {
          const double d = cv::norm(p - corners[k]);
          if (d < nearest) {
            nearest = d;
            spacing = square_per_marker * cv::norm(marker[0] - marker[1]);
          }
        }
      }
    }
    const int half_window = std::max(2, std::min(10, static_cast<int>(spacing / 3)));
    const cv::Point2f& c = corners[k];
    if (c.x < half_window + 1 || c.y < half_window + 1 || c.x > gray.cols - half_window - 2 ||
        c.y > gray.rows - half_window - 2) {
      continue;
    }
    std::vector<cv::Point2f> one = {c};
    cv::cornerSubPix(clean, one, cv::Size(half_window, half_window), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-5));
    // A corner that wanders off by more than its window found another edge.
    if (cv::norm(one[0] - c) > half_window) continue;
    refined->emplace_back(ids[k] + first_corner_id, Eigen::Vector2d(one[0].x + 0.5, one[0].y + 0.5));
  }
}

// Detects the markers once, refines them against each board (board f's
// marker ids start at f * spec.NumMarkers(), its corner ids at
// f * spec.NumCorners()), and collects every board's corners.
int DetectCharucoBoards(const cv::Mat& image, const CharucoSpec& spec, int num_boards, CharucoDetection* detection) {
  *detection = CharucoDetection();
  if (image.empty()) return 0;
  const cv::Mat gray = ToGray8(image);
  std::vector<cv::Ptr<cv::aruco::CharucoBoard>> boards;
  for (int f = 0; f < num_boards; ++f) boards.push_back(MakeBoard(spec, f * spec.NumMarkers()));
  Markers markers;
  if (!FindMarkers(gray, boards[0]->dictionary, &markers)) return 0;
  for (const auto& board : boards) {
    cv::aruco::refineDetectedMarkers(gray, board, markers.corners, markers.ids, markers.rejected);
  }
  detection->num_markers = static_cast<int>(markers.ids.size());
  const cv::Mat clean = PaintOverMarkers(gray, markers.corners);
  std::vector<std::pair<int, Eigen::Vector2d>> refined;
  for (int f = 0; f < num_boards; ++f) {
    InterpolateAndRefineCorners(gray, clean, boards[f], spec, markers, f * spec.NumCorners(), &refined);
  }
  std::sort(refined.begin(), refined.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [id, xy] : refined) {
    detection->corner_ids.push_back(id);
    detection->corners_px.push_back(xy);
  }
  return static_cast<int>(detection->corner_ids.size());
}

}  // namespace

int DetectCharuco(const cv::Mat& image, const CharucoSpec& spec, CharucoDetection* detection) {
  return DetectCharucoBoards(image, spec, 1, detection);
}

int DetectCharucoCube(const cv::Mat& image, const CharucoCubeSpec& spec, CharucoDetection* detection) {
  return DetectCharucoBoards(image, spec.face, CharucoCubeSpec::kNumFaces, detection);
}

cv::Mat DrawCharucoBoard(const CharucoSpec& spec, int px_per_square) {
  cv::Mat image;
  MakeBoard(spec)->draw(cv::Size(spec.squares_x * px_per_square, spec.squares_y * px_per_square), image, 0, 1);
  return image;
}

namespace {

// The two points farthest apart (quadratic, but views have at most a few
// hundred), and the unit direction between them.
void FarthestPair(const std::vector<Eigen::Vector3d>& target_points, size_t* a, Eigen::Vector3d* direction) {
  size_t b = 0;
  *a = 0;
  double farthest = -1;
  for (size_t i = 0; i < target_points.size(); ++i) {
    for (size_t j = i + 1; j < target_points.size(); ++j) {
      const double d = (target_points[i] - target_points[j]).squaredNorm();
      if (d > farthest) {
        farthest = d;
        *a = i;
        b = j;
      }
    }
  }
  *direction = (target_points[b] - target_points[*a]).normalized();
}

}  // namespace

bool PointsSpanPlane(const std::vector<Eigen::Vector3d>& target_points, double min_distance) {
  if (target_points.size() < 3) return false;
  size_t a = 0;
  Eigen::Vector3d direction;
  FarthestPair(target_points, &a, &direction);
  for (const Eigen::Vector3d& X : target_points) {
    if ((X - target_points[a]).cross(direction).norm() > min_distance) return true;
  }
  return false;
}

bool PointsSpanSpace(const std::vector<Eigen::Vector3d>& target_points, double min_distance) {
  if (target_points.size() < 3) return false;
  size_t a = 0;
  Eigen::Vector3d direction;
  FarthestPair(target_points, &a, &direction);
  Eigen::Vector3d off_line = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& X : target_points) {
    const Eigen::Vector3d d = (X - target_points[a]).cross(direction);
    if (d.squaredNorm() > off_line.squaredNorm()) off_line = d;
  }
  // Spanning a plane (PointsSpanPlane) is the farthest point off the line
  // being farther than min_distance; the pair search is done once for both.
  if (!(off_line.norm() > min_distance)) return false;
  // off_line is orthogonal to the plane through the line and that point.
  const Eigen::Vector3d normal = off_line.normalized();
  for (const Eigen::Vector3d& X : target_points) {
    if (std::abs((X - target_points[a]).dot(normal)) > min_distance) return true;
  }
  return false;
}

}  // namespace mvg
