#include "lib/calib/board_view.h"

#include "lib/calib/charuco.h"
#include "lib/calib/chessboard.h"

namespace mvg {

BoardView DetectBoardView(const cv::Mat& image, const BoardSpec& board) {
  BoardView view;
  const bool cube = board.kind == BoardSpec::Kind::kCharucoCube;
  const bool charuco = board.kind == BoardSpec::Kind::kCharuco || cube;
  const std::vector<Eigen::Vector3d> target = board.CornerPoints();
  try {
    if (charuco) {
      CharucoDetection detection;
      if (cube) {
        DetectCharucoCube(image, board.CharucoCube(), &detection);
      } else {
        DetectCharuco(image, board.charuco, &detection);
      }
      std::vector<Eigen::Vector3d> points;
      for (int id : detection.corner_ids) points.push_back(target[id]);
      // Zhang's homography needs 4 corners, not all on one line; DLT
      // resectioning (the cube) needs 6, not all on one plane.
      const size_t needed = cube ? 6 : 4;
      if (detection.corner_ids.size() < needed) {
        view.reason = std::to_string(detection.num_markers) + " markers, " +
                      std::to_string(detection.corner_ids.size()) + " ChArUco corners (" +
                      std::to_string(needed) + " needed)";
      } else if (!PointsSpanPlane(points, 0.5 * board.charuco.square)) {
        view.reason = "its " + std::to_string(detection.corner_ids.size()) + " ChArUco corners lie on one line";
      } else if (cube && !PointsSpanSpace(points, 0.5 * board.charuco.square)) {
        view.reason = "its " + std::to_string(detection.corner_ids.size()) +
                      " ChArUco corners lie on one plane (a cube view needs two faces)";
      } else {
        view.found = true;
        view.corners_px = std::move(detection.corners_px);
        view.corner_ids = std::move(detection.corner_ids);
      }
    } else {
      view.found = DetectChessboard(image, board.chessboard, &view.corners_px);
      if (view.found) {
        view.corner_ids.resize(view.corners_px.size());
        for (size_t k = 0; k < view.corner_ids.size(); ++k) view.corner_ids[k] = static_cast<int>(k);
      } else {
        view.reason = "no complete " + std::to_string(board.chessboard.cols) + "x" +
                      std::to_string(board.chessboard.rows) + " chessboard found";
      }
    }
  } catch (const cv::Exception& e) {
    view = BoardView{};
    view.reason = "OpenCV cannot process it (" + std::string(e.what()) + ")";
  }
  return view;
}

}  // namespace mvg
