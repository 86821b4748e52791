// Calibration time and accuracy, ours beside cv::calibrateCamera on the same
// corners: 20 views of a 9x6 board, 1280x960, 0.2 px noise, OPENCV model.
#include <benchmark/benchmark.h>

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

void BM_MvgCalibrate(benchmark::State& state) {
  const Data& data = GetData();
  CalibrationOptions options;
  options.model_id = CameraModelId::kOpenCV;
  options.width = 1280;
  options.height = 960;
  options.max_outlier_rounds = static_cast<int>(state.range(0));
  CalibrationResult result;
  for (auto _ : state) {
    result = Calibrate(data.views, options);
    benchmark::ClobberMemory();
  }
  if (!result.success) state.SkipWithError(result.error.c_str());
  state.counters["rms_px"] = result.rms_px;
  state.counters["f_err_px"] = std::abs(result.camera.FocalLengthX() - data.truth.FocalLengthX());
  state.counters["max_proj_px"] = MaxProjectionDifferencePx(data.truth, result.camera, 16, true);
}
BENCHMARK(BM_MvgCalibrate)->Arg(0)->Arg(3)->Unit(benchmark::kMillisecond);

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
  const Camera theirs = Camera::Create(
      1, CameraModelId::kOpenCV, 1280, 960,
      {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2) + 0.5, K.at<double>(1, 2) + 0.5, dist.at<double>(0),
       dist.at<double>(1), dist.at<double>(2), dist.at<double>(3)});
  state.counters["rms_px"] = rms;
  state.counters["f_err_px"] = std::abs(theirs.FocalLengthX() - data.truth.FocalLengthX());
  state.counters["max_proj_px"] = MaxProjectionDifferencePx(data.truth, theirs, 16, true);
}
BENCHMARK(BM_OpenCVCalibrateCamera)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvg

BENCHMARK_MAIN();
