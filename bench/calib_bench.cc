// Calibration time and accuracy, ours beside OpenCV's on the same corners,
// OPENCV model, 1280x960, 0.2 px noise, 20 views:
// - chessboard: a 9x6 board, whole in every view, beside cv::calibrateCamera;
// - ChArUco: partly visible 22x16-square boards reaching the image corners
//   and edges (tests/calib/synthetic_board.h, CoveringCharucoPoses), beside
//   cv::aruco::calibrateCameraCharuco on the same ids and corners.
#include <benchmark/benchmark.h>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>

#include "tests/calib/synthetic_board.h"

namespace mvg {
namespace {

const ChessboardSpec kBoard{9, 6, 0.04};

struct Data {
  Camera truth = Camera::Create(1, CameraModelId::kOpenCV, 1280, 960,
                                {1000, 1002, 645.3, 478.2, -0.22, 0.06, 0.0008, -0.0005});
  std::vector<CalibrationView> views;
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  Data() {
    std::mt19937_64 rng(7);
    std::vector<Rigid3d> poses;
    views = test::SyntheticViews(rng, truth, kBoard, 20, 0.2, 0.4, 1.2, &poses);
    for (const CalibrationView& view : views) {
      object_points.emplace_back();
      image_points.emplace_back();
      for (size_t k = 0; k < view.points2D_px.size(); ++k) {
        object_points.back().emplace_back(view.target_points[k].x(), view.target_points[k].y(), 0);
        image_points.back().emplace_back(view.points2D_px[k].x() - 0.5, view.points2D_px[k].y() - 0.5);
      }
    }
  }
};

const Data& GetData() {
  static const Data data;
  return data;
}

// mvg's Calibrate on `views` (OPENCV, 1280x960) with range(0) outlier
// rounds, and its errors against `truth`.
void RunMvgCalibrate(benchmark::State& state, const std::vector<CalibrationView>& views, const Camera& truth) {
  CalibrationOptions options;
  options.model_id = CameraModelId::kOpenCV;
  options.width = 1280;
  options.height = 960;
  options.max_outlier_rounds = static_cast<int>(state.range(0));
  CalibrationResult result;
  for (auto _ : state) {
    result = Calibrate(views, options);
    benchmark::ClobberMemory();
  }
  if (!result.success) state.SkipWithError(result.error.c_str());
  state.counters["rms_px"] = result.rms_px;
  state.counters["iterations"] = result.num_iterations;
  state.counters["f_err_px"] = std::abs(result.camera.FocalLengthX() - truth.FocalLengthX());
  state.counters["max_proj_px"] = MaxProjectionDifferencePx(truth, result.camera, 16, true);
}

void BM_MvgCalibrate(benchmark::State& state) { RunMvgCalibrate(state, GetData().views, GetData().truth); }
BENCHMARK(BM_MvgCalibrate)->Arg(0)->Arg(3)->Unit(benchmark::kMillisecond);

// OpenCV's K and 8 distortion coefficients as our OPENCV camera (pixel
// centres at integers there, at +0.5 here) and its errors against `truth`.
void ReportOpenCV(benchmark::State& state, const cv::Mat& K, const cv::Mat& dist, double rms, const Camera& truth) {
  const Camera theirs = Camera::Create(
      1, CameraModelId::kOpenCV, 1280, 960,
      {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2) + 0.5, K.at<double>(1, 2) + 0.5, dist.at<double>(0),
       dist.at<double>(1), dist.at<double>(2), dist.at<double>(3)});
  state.counters["rms_px"] = rms;
  state.counters["f_err_px"] = std::abs(theirs.FocalLengthX() - truth.FocalLengthX());
  state.counters["max_proj_px"] = MaxProjectionDifferencePx(truth, theirs, 16, true);
}

void BM_OpenCVCalibrateCamera(benchmark::State& state) {
  const Data& data = GetData();
  cv::Mat K, dist;
  double rms = 0;
  for (auto _ : state) {
    std::vector<cv::Mat> rvecs, tvecs;
    // CALIB_FIX_K3: the same 8-parameter model as COLMAP's OPENCV.
    rms = cv::calibrateCamera(data.object_points, data.image_points, cv::Size(1280, 960), K, dist, rvecs, tvecs,
                              cv::CALIB_FIX_K3);
    benchmark::DoNotOptimize(rms);
  }
  ReportOpenCV(state, K, dist, rms, data.truth);
}
BENCHMARK(BM_OpenCVCalibrateCamera)->Unit(benchmark::kMillisecond);

struct CharucoData {
  Camera truth = Camera::Create(1, CameraModelId::kOpenCV, 1280, 960,
                                {1000, 1002, 645.3, 478.2, -0.22, 0.06, 0.0008, -0.0005});
  CharucoSpec board;
  std::vector<CalibrationView> views;
  std::vector<std::vector<int>> ids;
  std::vector<std::vector<cv::Point2f>> corners;  // OpenCV pixel convention.
  size_t num_corners = 0;
  CharucoData() {
    std::string error;
    board = ParseTargetSpec("charuco:22x16:0.025:0.0175:DICT_5X5_250", &error)->charuco;
    std::mt19937_64 rng(8);
    std::normal_distribution<double> noise(0, 0.2);
    const std::vector<Eigen::Vector3d> targets = board.CornerPoints();
    for (const Rigid3d& pose : test::CoveringCharucoPoses(rng, truth, board, 20, 0.4, 0.9, 4, 50, 100, 20, 60)) {
      CalibrationView view;
      ids.emplace_back();
      corners.emplace_back();
      for (int k : test::VisibleCorners(truth, targets, pose, 4)) {
        const double dy = noise(rng), dx = noise(rng);  // gcc's order (tests/lint/one_draw_per_call.py)
        const Eigen::Vector2d xy = *truth.ImgFromCam(pose * targets[k]) + Eigen::Vector2d(dx, dy);
        view.points2D_px.push_back(xy);
        view.target_points.push_back(targets[k]);
        ids.back().push_back(k);
        corners.back().emplace_back(xy.x() - 0.5, xy.y() - 0.5);
      }
      num_corners += ids.back().size();
      views.push_back(view);
    }
  }
};

const CharucoData& GetCharucoData() {
  static const CharucoData data;
  return data;
}

void BM_MvgCalibrateCharuco(benchmark::State& state) {
  const CharucoData& data = GetCharucoData();
  RunMvgCalibrate(state, data.views, data.truth);
  state.counters["corners"] = static_cast<double>(data.num_corners);
}
BENCHMARK(BM_MvgCalibrateCharuco)->Arg(0)->Arg(3)->Unit(benchmark::kMillisecond);

void BM_OpenCVCalibrateCameraCharuco(benchmark::State& state) {
  const CharucoData& data = GetCharucoData();
  // OpenCV's board frame is ours moved by one square (CharucoSpec): the
  // intrinsics do not see it.
  const cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      data.board.squares_x, data.board.squares_y, static_cast<float>(data.board.square),
      static_cast<float>(data.board.marker), cv::aruco::getPredefinedDictionary(data.board.dictionary));
  cv::Mat K, dist;
  double rms = 0;
  for (auto _ : state) {
    std::vector<cv::Mat> rvecs, tvecs;
    rms = cv::aruco::calibrateCameraCharuco(data.corners, data.ids, board, cv::Size(1280, 960), K, dist, rvecs, tvecs,
                                            cv::CALIB_FIX_K3);
    benchmark::DoNotOptimize(rms);
  }
  state.counters["corners"] = static_cast<double>(data.num_corners);
  ReportOpenCV(state, K, dist, rms, data.truth);
}
BENCHMARK(BM_OpenCVCalibrateCameraCharuco)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvg

BENCHMARK_MAIN();
