// End-to-end tests of mvg-calibrate on rasterized chessboard images and on
// correspondence files, run as a user would.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "lib/io/colmap_model.h"
#include "tests/calib/synthetic_board.h"

namespace mvg {
namespace {

using test::RunCommand;

const ChessboardSpec kBoard{9, 6, 0.04};

std::string Calibrate() { return test::ToolPath("calibrate"); }

Camera ReadCamera(const std::string& path) {
  std::map<camera_t, Camera> cameras;
  std::string error;
  EXPECT_TRUE(ReadColmapCameras(path, &cameras, &error)) << error;
  return cameras.empty() ? Camera() : cameras.begin()->second;
}

// Drops the first line (the "written by" comment naming the command line).
std::string WithoutFirstLine(const std::string& text) { return text.substr(text.find('\n') + 1); }

class MvgCalibrate : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::MakeTempDir());
    auto rng = std::mt19937_64(42);
    const test::BoardRasterizer rasterizer(Truth(), 3);
    RunCommand("mkdir -p " + *dir_ + "/images");
    for (int v = 0; v < 12; ++v) {
      const Rigid3d pose = test::RandomBoardPose(rng, Truth(), kBoard, 0.4, 0.9, 45, 30);
      char name[64];
      std::snprintf(name, sizeof(name), "/images/view_%02d.png", v);
      cv::imwrite(*dir_ + name, rasterizer.Render(kBoard, pose));
    }
    // A view without a board must be reported by name and skipped.
    cv::imwrite(*dir_ + "/images/zz_blank.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  }
  static void TearDownTestSuite() { delete dir_; }
  static Camera Truth() {
    return Camera::Create(1, CameraModelId::kOpenCV, 640, 480, {520, 521, 322.2, 239.1, -0.15, 0.03, 0.0004, -0.0003});
  }
  static std::string* dir_;
};
std::string* MvgCalibrate::dir_ = nullptr;

TEST_F(MvgCalibrate, CalibratesRenderedImages) {
  const std::string out = *dir_ + "/run1";
  RunCommand("mkdir -p " + out);
  const auto result = RunCommand(Calibrate() + " --images " + *dir_ + "/images --board chessboard:9x6:0.04 --model OPENCV"
                                 " --out " + out + "/cameras.txt --report " + out + "/report.json --plots " + out + "/plots");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.err.find("skipped zz_blank.png"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("RMS reprojection error"), std::string::npos);
  const Camera camera = ReadCamera(out + "/cameras.txt");
  const Camera truth = Truth();
  EXPECT_EQ(camera.ModelName(), "OPENCV");
  EXPECT_NEAR(camera.FocalLengthX(), truth.FocalLengthX(), 1e-3 * truth.FocalLengthX());
  EXPECT_NEAR(camera.PrincipalPointX(), truth.PrincipalPointX(), 0.5);
  EXPECT_NEAR(camera.PrincipalPointY(), truth.PrincipalPointY(), 0.5);
  EXPECT_LT(MaxProjectionDifferencePx(truth, camera), 0.1);
  const std::string report = test::ReadFile(out + "/report.json");
  EXPECT_NE(report.find("\"skipped_views\""), std::string::npos);
  EXPECT_NE(report.find("zz_blank.png"), std::string::npos);
  EXPECT_NE(report.find("\"param_stddevs\""), std::string::npos);
  EXPECT_NE(report.find("\"cam_from_target\""), std::string::npos);
  EXPECT_EQ(RunCommand("test -s " + out + "/plots/residuals.png && test -s " + out + "/plots/distortion.png").exit_code, 0);
  // Same inputs, other thread count: the same bytes (apart from the comment
  // and the "command" entry that record the command line).
  const std::string out2 = *dir_ + "/run2";
  RunCommand("mkdir -p " + out2);
  ASSERT_EQ(RunCommand(Calibrate() + " -q --threads 1 --images " + *dir_ + "/images --board chessboard:9x6:0.04"
                       " --model OPENCV --out " + out2 + "/cameras.txt --report " + out2 + "/report.json").exit_code, 0);
  EXPECT_EQ(WithoutFirstLine(test::ReadFile(out + "/cameras.txt")), WithoutFirstLine(test::ReadFile(out2 + "/cameras.txt")));
  auto without_command = [](std::string s) {
    const size_t at = s.find("\"command\"");
    return s.erase(at, s.find('\n', at) - at);
  };
  EXPECT_EQ(without_command(report), without_command(test::ReadFile(out2 + "/report.json")));
}

TEST_F(MvgCalibrate, CorrespondenceFileInput) {
  auto rng = test::TestRng();
  std::vector<Rigid3d> poses;
  const Camera truth = Truth();
  const auto views = test::SyntheticViews(rng, truth, kBoard, 10, 0.1, 0.4, 0.9, &poses);
  const std::string path = *dir_ + "/corners.txt";
  std::ofstream file(path);
  file.precision(17);
  file << "# VIEW X Y Z x y\n";
  for (const auto& view : views) {
    for (size_t k = 0; k < view.points2D_px.size(); ++k) {
      file << view.name << " " << view.target_points[k].transpose() << " " << view.points2D_px[k].transpose() << "\n";
    }
  }
  file.close();
  const auto result = RunCommand(Calibrate() + " --correspondences " + path + " --image-size 640x480 --model OPENCV --out " +
                                 *dir_ + "/corr_cameras.txt");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_LT(MaxProjectionDifferencePx(truth, ReadCamera(*dir_ + "/corr_cameras.txt")), 0.1);
}

TEST_F(MvgCalibrate, BadInputIsAClearErrorAndWritesNothing) {
  const std::string out = *dir_ + "/bad";
  RunCommand("mkdir -p " + out + "/empty && echo keep > " + out + "/cameras.txt");
  auto run = [&](const std::string& args) { return RunCommand(Calibrate() + " " + args + " --out " + out + "/cameras.txt"); };
  auto expect_error = [&](const std::string& args, const std::string& fragment, int code = 1) {
    const auto result = run(args);
    EXPECT_EQ(result.exit_code, code) << args;
    EXPECT_NE(result.err.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << result.err;
  };
  expect_error("--images " + out + "/nope --board chessboard:9x6:0.04", "error: --images folder does not exist");
  expect_error("--images " + *dir_ + "/images --board chessboard:9x6", "error: --board: expected chessboard:COLSxROWS:SQUARE");
  expect_error("--images " + *dir_ + "/images", "error: --board is needed");
  expect_error("--images " + *dir_ + "/images --board chessboard:9x6:0.04 --model KANNALA", "unknown camera model: KANNALA");
  expect_error("--images " + out + "/empty --board chessboard:9x6:0.04", "error: no images");
  // A board of the wrong size is found in no view.
  expect_error("--images " + *dir_ + "/images --board chessboard:7x5:0.04", "calibration failed: need at least 3 views");
  test::WriteFile(out + "/corr.txt", "a 0 0 0 1 2\nb 0 0 zero 1 2\n");
  expect_error("--correspondences " + out + "/corr.txt --image-size 640x480", "corr.txt:2: Z is not a number: 'zero'");
  expect_error("--correspondences " + out + "/corr.txt --image-size 640", "--image-size must be WxH");
  expect_error("--images a --correspondences b", "excludes", 2);
  EXPECT_EQ(test::ReadFile(out + "/cameras.txt"), "keep\n");  // Untouched by every failure.
  // Images of different sizes.
  RunCommand("mkdir -p " + out + "/mixed && cp " + *dir_ + "/images/view_0[0-3].png " + out + "/mixed");
  cv::imwrite(out + "/mixed/view_99.png", cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)));
  expect_error("--images " + out + "/mixed --board chessboard:9x6:0.04", "view_99.png is 100x100, the others 640x480");
  const auto help = RunCommand(Calibrate() + " --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("Examples:"), std::string::npos);
}

}  // namespace
}  // namespace mvg
