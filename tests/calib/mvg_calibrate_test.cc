// End-to-end tests of mvg-calibrate on rasterized chessboard images and on
// correspondence files, run as a user would.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lib/calib/charuco.h"
#include "lib/io/colmap_model.h"
#include "tests/calib/synthetic_board.h"

namespace mvg {
namespace {

using test::RunCommand;

const ChessboardSpec kBoard{12, 9, 0.025};

std::string Calibrate() { return test::ToolPath("calibrate"); }

Camera ReadCamera(const std::string& path) {
  std::map<camera_t, Camera> cameras;
  std::string error;
  EXPECT_TRUE(ReadColmapCameras(path, &cameras, &error)) << error;
  return cameras.empty() ? Camera() : cameras.begin()->second;
}

// Drops the first line (the "written by" comment naming the command line).
std::string WithoutFirstLine(const std::string& text) { return text.substr(text.find('\n') + 1); }

Camera TrueOpenCV() {
  return Camera::Create(1, CameraModelId::kOpenCV, 1280, 960, {1000, 1002, 645.3, 478.2, -0.22, 0.06, 0.0008, -0.0005});
}
Camera TrueFisheye() {
  return Camera::Create(1, CameraModelId::kOpenCVFisheye, 1280, 960, {420, 421, 641.2, 481.7, 0.03, -0.01, 0.002, -0.0003});
}

// Renders `num_views` anti-aliased images of the board into dir/images;
// returns the grid pixels (16 px apart) inside the convex hull of all
// corners, the part of the image the calibration has data for.
std::vector<Eigen::Vector2d> RenderSequence(const Camera& truth, const std::string& dir, int num_views, double min_depth,
                                            double max_depth, uint64_t seed) {
  std::vector<Eigen::Vector2d> all_corners;
  std::mt19937_64 rng(seed);
  const test::BoardRasterizer rasterizer(truth, 2);
  RunCommand("mkdir -p " + dir + "/images");
  for (int v = 0; v < num_views; ++v) {
    const Rigid3d pose = test::RandomBoardPose(rng, truth, kBoard, min_depth, max_depth, 60, 20, 20);
    char name[64];
    std::snprintf(name, sizeof(name), "/images/view_%02d.png", v);
    cv::imwrite(dir + name, rasterizer.Render(kBoard, pose));
    for (const Eigen::Vector3d& X : kBoard.CornerPoints()) {
      all_corners.push_back(*truth.ImgFromCam(pose * X));
    }
  }
  return test::GridInsideHull(all_corners, truth);
}

// ctest runs every test in a process of its own, so each test renders only
// the images it needs, into its own folder.
class MvgCalibrate : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::MakeTempDir(); }
  // 20 OPENCV views plus a blank image (a view without a board).
  std::vector<Eigen::Vector2d> RenderOpenCV(int num_views = 20) {
    const auto covered = RenderSequence(TrueOpenCV(), dir_ + "/opencv", num_views, 0.3, 0.7, 42);
    cv::imwrite(dir_ + "/opencv/images/zz_blank.png", cv::Mat(960, 1280, CV_8UC1, cv::Scalar(128)));
    return covered;
  }
  std::string dir_;
};
// The acceptance bar on rendered sequences (20 views, 1280x960): focal
// within 0.1%, principal point within 0.5 px, projection within 0.1 px of
// truth (up to the implied rotation, as mrcal compares) wherever the boards
// were seen; over the whole image, including the corners no board reached
// and the model extrapolates to, within max_whole_image_px.
void ExpectAcceptance(const Camera& truth, const Camera& camera, const std::vector<Eigen::Vector2d>& covered,
                      double max_whole_image_px) {
  EXPECT_EQ(camera.model_id, truth.model_id);
  EXPECT_NEAR(camera.FocalLengthX(), truth.FocalLengthX(), 1e-3 * truth.FocalLengthX());
  EXPECT_NEAR(camera.FocalLengthY(), truth.FocalLengthY(), 1e-3 * truth.FocalLengthY());
  EXPECT_NEAR(camera.PrincipalPointX(), truth.PrincipalPointX(), 0.5);
  EXPECT_NEAR(camera.PrincipalPointY(), truth.PrincipalPointY(), 0.5);
  const double covered_px = MaxProjectionDifferencePx(truth, camera, covered, true);
  const double whole_px = MaxProjectionDifferencePx(truth, camera, 16, true);
  EXPECT_LT(covered_px, 0.1);
  EXPECT_LT(whole_px, max_whole_image_px);
  std::printf("%s: f err %.4f%%, pp err (%.3f, %.3f) px; max projection diff %.4f px where the boards were seen "
              "(%zu grid points), %.4f px over the whole image (fitted rotation), %.4f px (literal)\n",
              truth.ModelName().c_str(), 100 * std::abs(camera.FocalLengthX() / truth.FocalLengthX() - 1),
              camera.PrincipalPointX() - truth.PrincipalPointX(), camera.PrincipalPointY() - truth.PrincipalPointY(),
              covered_px, covered.size(), whole_px, MaxProjectionDifferencePx(truth, camera));
}

TEST_F(MvgCalibrate, CalibratesRenderedOpenCVSequence) {
  const std::vector<Eigen::Vector2d> covered = RenderOpenCV();
  const std::string out = dir_ + "/opencv/run1";
  RunCommand("mkdir -p " + out);
  const auto result = RunCommand(Calibrate() + " --images " + dir_ + "/opencv/images --board chessboard:12x9:0.025 --camera-model OPENCV"
                                 " --out " + out + "/cameras.txt --report " + out + "/report.json --plots " + out + "/plots");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::printf("%s", result.err.c_str());
  EXPECT_NE(result.err.find("skipped zz_blank.png"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("RMS reprojection error"), std::string::npos);
  ExpectAcceptance(TrueOpenCV(), ReadCamera(out + "/cameras.txt"), covered, 0.15);
  const std::string report = test::ReadFile(out + "/report.json");
  EXPECT_NE(report.find("\"skipped_views\""), std::string::npos);
  EXPECT_NE(report.find("zz_blank.png"), std::string::npos);
  EXPECT_NE(report.find("\"param_stddevs\""), std::string::npos);
  EXPECT_NE(report.find("\"cam_from_target\""), std::string::npos);
  EXPECT_EQ(RunCommand("test -s " + out + "/plots/residuals.png && test -s " + out + "/plots/distortion.png").exit_code, 0);
}

// Same inputs, other thread count: the same bytes (apart from the comment
// and the "command" entry that record the command line).
TEST_F(MvgCalibrate, OutputsDoNotDependOnThreads) {
  RenderOpenCV(6);
  std::string outputs[2];
  for (int threads : {1, 2}) {
    const std::string out = dir_ + "/out" + std::to_string(threads);
    RunCommand("mkdir -p " + out);
    ASSERT_EQ(RunCommand(Calibrate() + " -q --threads " + std::to_string(threads) + " --images " + dir_ +
                         "/opencv/images --board chessboard:12x9:0.025 --camera-model OPENCV --out " + out + "/cameras.txt --report " +
                         out + "/report.json").exit_code, 0);
    std::string report = test::ReadFile(out + "/report.json");
    const size_t at = report.find("\"command\"");
    report.erase(at, report.find('\n', at) - at);
    outputs[threads - 1] = WithoutFirstLine(test::ReadFile(out + "/cameras.txt")) + report;
  }
  EXPECT_EQ(outputs[0], outputs[1]);
}

TEST_F(MvgCalibrate, CalibratesRenderedFisheyeSequence) {
  const auto covered = RenderSequence(TrueFisheye(), dir_ + "/fisheye", 20, 0.15, 0.35, 43);
  const std::string out = dir_ + "/fisheye/run";
  RunCommand("mkdir -p " + out);
  const auto result = RunCommand(Calibrate() + " --images " + dir_ + "/fisheye/images --board chessboard:12x9:0.025"
                                 " --camera-model OPENCV_FISHEYE --out " + out + "/cameras.txt");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::printf("%s", result.err.c_str());
  ExpectAcceptance(TrueFisheye(), ReadCamera(out + "/cameras.txt"), covered, 0.3);
}

// ChArUco sequences that cover the whole image: partly visible boards
// anchored at the image's corners and edge midpoints (and anywhere), so that
// no part of the image is extrapolated. Board 22 x 16 squares of 2.5 cm
// (315 inner corners), markers 1.75 cm, DICT_5X5_250; every view shows at
// least 100 corners, tilted 20 to 60 degrees from facing the camera.
const char* kCharucoBoardFlag = "charuco:22x16:0.025:0.0175:DICT_5X5_250";

CharucoSpec CharucoBoard() {
  std::string error;
  return ParseTargetSpec(kCharucoBoardFlag, &error)->charuco;
}

// A fisheye whose whole image a board in front of the camera can reach: the
// image corners are 74.4 degrees off the axis (diagonal field of view 148
// degrees, 120 degrees horizontally; the test prints them).
Camera TrueWideFisheye() {
  return Camera::Create(1, CameraModelId::kOpenCVFisheye, 1280, 960, {600, 601, 641.2, 481.7, 0.03, -0.01, 0.002, -0.0003});
}

// Off-axis angle of the ray through pixel xy, degrees.
double OffAxisDeg(const Camera& camera, const Eigen::Vector2d& xy) {
  return AngleBetweenDeg(camera.CamFromImg(xy), Eigen::Vector3d::UnitZ());
}

// Renders the covering ChArUco views into dir/images, plus a blank image and
// one whose board is almost all out of view (both must be skipped by name);
// returns the grid pixels inside the hull of the visible corners.
std::vector<Eigen::Vector2d> RenderCharucoSequence(const Camera& truth, const std::string& dir, int num_views,
                                                   double min_distance, double max_distance, uint64_t seed) {
  const CharucoSpec board = CharucoBoard();
  const cv::Mat texture = DrawCharucoBoard(board, 50);
  std::mt19937_64 rng(seed);
  // 3 x 3 samples a pixel: corner residuals about 0.065 px RMS (2 x 2 give
  // 0.08 px, and the whole-image difference then spreads to 0.05-0.18 px
  // over seeds).
  const test::BoardRasterizer rasterizer(truth, 3);
  RunCommand("mkdir -p " + dir + "/images");
  const std::vector<Rigid3d> poses =
      test::CoveringCharucoPoses(rng, truth, board, num_views, min_distance, max_distance, 4, 50, 100, 20, 60);
  std::vector<Eigen::Vector2d> seen;
  const std::vector<Eigen::Vector3d> targets = board.CornerPoints();
  for (size_t v = 0; v < poses.size(); ++v) {
    char name[64];
    std::snprintf(name, sizeof(name), "/images/view_%02zu.png", v);
    cv::imwrite(dir + name, rasterizer.Render(board, texture, poses[v]));
    for (int k : test::VisibleCorners(truth, targets, poses[v], 4)) seen.push_back(*truth.ImgFromCam(poses[v] * targets[k]));
  }
  cv::imwrite(dir + "/images/zz_blank.png", cv::Mat(truth.height, truth.width, CV_8UC1, cv::Scalar(128)));
  // The board's last corner just inside the top-left image corner: one
  // corner at most, all else out of view.
  const Eigen::Vector3d last = targets.back();
  const Rigid3d outside = test::BoardPoseThrough(truth, Eigen::Vector2d(30, 30), last, 0.5 * (min_distance + max_distance),
                                                 0, 0, 0);
  cv::imwrite(dir + "/images/zz_outside.png", rasterizer.Render(board, texture, outside));
  return test::GridInsideHull(seen, truth);
}

void CalibrateCharucoSequence(const Camera& truth, const std::string& dir, double min_distance, double max_distance,
                              uint64_t seed) {
  const auto covered = RenderCharucoSequence(truth, dir, 20, min_distance, max_distance, seed);
  const std::string out = dir + "/run";
  RunCommand("mkdir -p " + out);
  const auto result = RunCommand(Calibrate() + " --images " + dir + "/images --board " + kCharucoBoardFlag + " --camera-model " +
                                 truth.ModelName() + " --out " + out + "/cameras.txt --report " + out + "/report.json");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::printf("%s", result.err.c_str());
  EXPECT_NE(result.err.find("20 views with a target, 2 skipped"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("skipped zz_blank.png: 0 markers, 0 ChArUco corners (4 needed)"), std::string::npos);
  EXPECT_NE(result.err.find("skipped zz_outside.png"), std::string::npos);
  // The boards reach the whole image: the acceptance bar holds everywhere.
  const Camera camera = ReadCamera(out + "/cameras.txt");
  ExpectAcceptance(truth, camera, covered, 0.1);
  const std::string report = test::ReadFile(out + "/report.json");
  EXPECT_NE(report.find("\"corner_ids\""), std::string::npos);
}

TEST_F(MvgCalibrate, CalibratesCharucoFisheyeSequenceOverTheWholeImage) {
  const Camera truth = TrueWideFisheye();
  std::printf("lens: image corner %.1f deg off axis, diagonal field of view %.1f deg, horizontal %.1f deg\n",
              OffAxisDeg(truth, {0, 0}), OffAxisDeg(truth, {0, 0}) + OffAxisDeg(truth, {1280, 960}),
              OffAxisDeg(truth, {0, 481.7}) + OffAxisDeg(truth, {1280, 481.7}));
  EXPECT_LT(OffAxisDeg(truth, {0, 0}), 80);
  CalibrateCharucoSequence(truth, dir_ + "/charuco_fisheye", 0.25, 0.6, 44);
}

TEST_F(MvgCalibrate, CalibratesCharucoOpenCVSequenceOverTheWholeImage) {
  CalibrateCharucoSequence(TrueOpenCV(), dir_ + "/charuco_opencv", 0.4, 0.9, 45);
}

TEST_F(MvgCalibrate, CorrespondenceFileInput) {
  auto rng = test::TestRng();
  std::vector<Rigid3d> poses;
  const Camera truth = TrueOpenCV();
  // Exact corners: the 17-digit file carries them losslessly, so the truth
  // comes back to 1e-6.
  const auto views = test::SyntheticViews(rng, truth, kBoard, 10, 0.0, 0.3, 0.7, &poses);
  const std::string path = dir_ + "/corners.txt";
  std::ofstream file(path);
  file.precision(17);
  file << "# VIEW X Y Z x y\n";
  for (const auto& view : views) {
    for (size_t k = 0; k < view.points2D_px.size(); ++k) {
      file << view.name << " " << view.target_points[k].transpose() << " " << view.points2D_px[k].transpose() << "\n";
    }
  }
  file.close();
  const auto result = RunCommand(Calibrate() + " --correspondences " + path + " --image-size 1280x960 --camera-model OPENCV --out " +
                                 dir_ + "/corr_cameras.txt");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const Camera camera = ReadCamera(dir_ + "/corr_cameras.txt");
  for (size_t i = 0; i < truth.params.size(); ++i) {
    EXPECT_NEAR(camera.params[i], truth.params[i], 1e-6 * std::max(1.0, std::abs(truth.params[i]))) << i;
  }
}

TEST_F(MvgCalibrate, BadInputIsAClearErrorAndWritesNothing) {
  RenderOpenCV(2);
  const std::string out = dir_ + "/bad";
  RunCommand("mkdir -p " + out + "/empty && echo keep > " + out + "/cameras.txt");
  auto run = [&](const std::string& args) { return RunCommand(Calibrate() + " " + args + " --out " + out + "/cameras.txt"); };
  auto expect_error = [&](const std::string& args, const std::string& fragment, int code = 1) {
    const auto result = run(args);
    EXPECT_EQ(result.exit_code, code) << args;
    EXPECT_NE(result.err.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << result.err;
  };
  expect_error("--images " + out + "/nope --board chessboard:9x6:0.04", "error: --images folder does not exist");
  const std::string images = dir_ + "/opencv/images";
  expect_error("--images " + images + " --board chessboard:9x6", "error: --board: expected chessboard:COLSxROWS:SQUARE");
  expect_error("--images " + images, "error: --board is needed");
  expect_error("--images " + images + " --board chessboard:9x6:0.04 --camera-model KANNALA", "--camera-model: unknown model 'KANNALA'");
  expect_error("--images " + out + "/empty --board chessboard:9x6:0.04", "error: no images");
  // Too few views with a board: two good images and a blank one.
  RunCommand("mkdir -p " + out + "/few && cp " + images + "/view_0[01].png " + images + "/zz_blank.png " + out + "/few");
  expect_error("--images " + out + "/few --board chessboard:12x9:0.025", "calibration failed: need at least 3 views");
  test::WriteFile(out + "/corr.txt", "a 0 0 0 1 2\nb 0 0 zero 1 2\n");
  expect_error("--correspondences " + out + "/corr.txt --image-size 640x480", "corr.txt:2: Z is not a number: 'zero'");
  expect_error("--correspondences " + out + "/corr.txt --image-size 640", "--image-size must be WxH");
  expect_error("--images a --correspondences b", "excludes", 2);
  EXPECT_EQ(test::ReadFile(out + "/cameras.txt"), "keep\n");  // Untouched by every failure.
  // Images of different sizes.
  RunCommand("mkdir -p " + out + "/mixed && cp " + images + "/view_0[0-1].png " + out + "/mixed");
  cv::imwrite(out + "/mixed/view_99.png", cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)));
  expect_error("--images " + out + "/mixed --board chessboard:12x9:0.025", "view_99.png is 100x100, the others 1280x960");
  // A 1x1 image (OpenCV's detectors assert on it) and a PNG whose header
  // claims 100000x100000: a clear error naming the image, never an abort,
  // with any thread count (it used to be an uncaught cv::Exception on a
  // worker thread).
  RunCommand("mkdir -p " + out + "/tiny");
  cv::imwrite(out + "/tiny/one_pixel.png", cv::Mat(1, 1, CV_8UC1, cv::Scalar(128)));
  for (const char* threads : {"1", "2"}) {
    expect_error("--images " + out + "/tiny --board chessboard:12x9:0.025 --threads " + threads, "error:");
    const auto result = run("--images " + out + "/tiny --board chessboard:12x9:0.025 --threads " + threads);
    EXPECT_EQ(result.err.find("terminate"), std::string::npos) << result.err;
  }
  RunCommand("mkdir -p " + out + "/huge");
  {
    // A valid 1x1 PNG with its IHDR width and height patched to 100000
    // (the IHDR CRC then mismatches: libpng refuses it).
    std::vector<uchar> png;
    cv::imencode(".png", cv::Mat(1, 1, CV_8UC1, cv::Scalar(0)), png);
    const uint32_t side = 100000;
    const unsigned char be[4] = {uchar(side >> 24), uchar(side >> 16), uchar(side >> 8), uchar(side)};
    for (int k = 0; k < 4; ++k) png[16 + k] = png[20 + k] = be[k];
    std::ofstream(out + "/huge/claims_huge.png", std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
  }
  expect_error("--images " + out + "/huge --board chessboard:12x9:0.025", "claims_huge.png");
  EXPECT_EQ(test::ReadFile(out + "/cameras.txt"), "keep\n");
  const auto help = RunCommand(Calibrate() + " --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("Examples:"), std::string::npos);
}

}  // namespace
}  // namespace mvg

namespace mvg {
namespace {

// The whole rig: mvg-render draws a chessboard sequence with a known OPENCV
// camera, mvg-calibrate recovers it and scores itself against gt/cameras.txt.
TEST(MvgCalibrateOnMvgRender, RecoversTheRenderedCamera) {
  const std::string dir = test::MakeTempDir();
  const auto render = RunCommand(test::ToolPath("render") +
                                 " -q --scene builtin:chessboard --board chessboard:12x9:0.025 --views 20 --image-size 1280x960"
                                 " --camera-model OPENCV --camera-params 1000,1002,645.3,478.2,-0.22,0.06,0.0008,-0.0005 --supersample 3"
                                 " --seed 3 --out " + dir);
  ASSERT_EQ(render.exit_code, 0) << render.err;
  const auto result = RunCommand(Calibrate() + " --images " + dir + "/images --board chessboard:12x9:0.025 --camera-model OPENCV"
                                 " --out " + dir + "/cameras.txt --report " + dir + "/report.json --compare " + dir +
                                 "/gt/cameras.txt");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::printf("%s", result.err.c_str());
  const Camera truth = ReadCamera(dir + "/gt/cameras.txt");
  const Camera camera = ReadCamera(dir + "/cameras.txt");
  EXPECT_NEAR(camera.FocalLengthX(), truth.FocalLengthX(), 1e-3 * truth.FocalLengthX());
  EXPECT_NEAR(camera.FocalLengthY(), truth.FocalLengthY(), 1e-3 * truth.FocalLengthY());
  EXPECT_NEAR(camera.PrincipalPointX(), truth.PrincipalPointX(), 0.5);
  EXPECT_NEAR(camera.PrincipalPointY(), truth.PrincipalPointY(), 0.5);
  // The acceptance bar over the whole image (measured: 0.085 px).
  EXPECT_LT(MaxProjectionDifferencePx(truth, camera, 16, true), 0.1);
  EXPECT_NE(test::ReadFile(dir + "/report.json").find("\"max_projection_difference_px\""), std::string::npos);
  // A model mismatch is caught after calibrating: 3 images suffice (and a
  // third of the detection time).
  RunCommand("mkdir -p " + dir + "/three && cp " + dir + "/images/00000[1-3].png " + dir + "/three");
  const auto mismatch = RunCommand(Calibrate() + " --images " + dir + "/three --board chessboard:12x9:0.025 --camera-model PINHOLE"
                                   " --out " + dir + "/pinhole.txt --compare " + dir + "/gt/cameras.txt");
  EXPECT_EQ(mismatch.exit_code, 1);
  EXPECT_NE(mismatch.err.find("holds a OPENCV 1280x960 camera, the result is PINHOLE"), std::string::npos) << mismatch.err;
}

}  // namespace
}  // namespace mvg

#include "synth/ground_truth.h"

namespace mvg {
namespace {

// Runs `detect` on every view of mvg-render's corner truth in dir: each
// detected id must be one the truth lists for that view, and at least 90% of
// num_corners must be found. Prints and bounds the error against the truth
// (RMS 0.1 px, max 0.3 px); returns the truth pixels of the detected corners
// and, per view, the detected ids.
struct DetectionsAgainstTruth {
  std::vector<Eigen::Vector2d> seen_px;
  std::vector<std::vector<int>> corner_ids;
};
DetectionsAgainstTruth CompareDetectionsWithTruth(const synth::CornerTruth& truth, const std::string& dir, int num_corners,
                                                  const std::function<void(const cv::Mat&, CharucoDetection*)>& detect,
                                                  const char* label) {
  DetectionsAgainstTruth result;
  double sum = 0, max_error = 0;
  size_t count = 0;
  for (const synth::CornerView& view : truth.views) {
    std::map<int, Eigen::Vector2d> true_xy;
    for (const auto& corner : view.corners) true_xy[corner.corner_id] = corner.xy;
    CharucoDetection detection;
    detect(cv::imread(dir + "/images/" + view.name, cv::IMREAD_GRAYSCALE), &detection);
    EXPECT_GE(detection.corner_ids.size(), 0.9 * num_corners) << view.name;
    for (size_t k = 0; k < detection.corner_ids.size(); ++k) {
      const auto it = true_xy.find(detection.corner_ids[k]);
      if (it == true_xy.end()) {
        ADD_FAILURE() << view.name << " corner " << detection.corner_ids[k] << " is not in corners.txt";
        continue;
      }
      const double e = (detection.corners_px[k] - it->second).norm();
      sum += e * e;
      max_error = std::max(max_error, e);
      ++count;
      result.seen_px.push_back(it->second);
    }
    result.corner_ids.push_back(detection.corner_ids);
  }
  EXPECT_GT(count, 0u);
  std::printf("mvg-render %s: %zu corners, RMS error against corners.txt %.4f px, max %.4f px\n", label, count,
              std::sqrt(sum / std::max<size_t>(count, 1)), max_error);
  EXPECT_LT(std::sqrt(sum / std::max<size_t>(count, 1)), 0.1);
  EXPECT_LT(max_error, 0.3);
  return result;
}

// mvg-render's builtin:charuco: the corners detected in its images carry the
// ids and positions of its corners.txt, and mvg-calibrate recovers the
// camera from them.
TEST(MvgCalibrateOnMvgRender, CharucoCornerTruthIdsMatchDetections) {
  const std::string dir = test::MakeTempDir();
  const auto render = RunCommand(test::ToolPath("render") +
                                 " -q --scene builtin:charuco --board charuco:12x9:0.03:0.021:DICT_5X5_250 --views 10"
                                 " --image-size 1280x960 --camera-model OPENCV --camera-params 1000,1002,645.3,478.2,-0.22,0.06,0.0008,-0.0005"
                                 " --supersample 2 --seed 4 --out " + dir);
  ASSERT_EQ(render.exit_code, 0) << render.err;
  synth::CornerTruth truth;
  std::string error;
  ASSERT_TRUE(synth::ReadCornerTruth(dir + "/corners.txt", &truth, &error)) << error;
  EXPECT_TRUE(truth.target.board.IsCharuco());
  EXPECT_EQ(truth.target.board.charuco.dictionary_name, "DICT_5X5_250");
  const CharucoSpec board = ParseTargetSpec("charuco:12x9:0.03:0.021:DICT_5X5_250", &error)->charuco;
  ASSERT_EQ(truth.target.board.CornerCols(), board.CornerCols());
  ASSERT_EQ(truth.views.size(), 10u);
  CompareDetectionsWithTruth(truth, dir, board.NumCorners(),
                             [&](const cv::Mat& image, CharucoDetection* detection) { DetectCharuco(image, board, detection); },
                             "ChArUco");
  const auto result = RunCommand(Calibrate() + " --images " + dir + "/images --board charuco:12x9:0.03:0.021 --camera-model OPENCV"
                                 " --out " + dir + "/cameras.txt --compare " + dir + "/gt/cameras.txt");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::printf("%s", result.err.c_str());
  const Camera true_camera = ReadCamera(dir + "/gt/cameras.txt");
  const Camera camera = ReadCamera(dir + "/cameras.txt");
  EXPECT_NEAR(camera.FocalLengthX(), true_camera.FocalLengthX(), 1e-3 * true_camera.FocalLengthX());
  EXPECT_NEAR(camera.PrincipalPointX(), true_camera.PrincipalPointX(), 0.5);
  EXPECT_NEAR(camera.PrincipalPointY(), true_camera.PrincipalPointY(), 0.5);
}

// --trajectory cover: partly visible ChArUco boards whose detectable corners
// reach every image corner, rendered through a wide fisheye.
TEST(MvgCalibrateOnMvgRender, CoverTrajectoryReachesTheImageCorners) {
  const std::string dir = test::MakeTempDir();
  const auto render = RunCommand(test::ToolPath("render") +
                                 " -q --scene builtin:charuco --board charuco:22x16:0.025:0.0175 --trajectory cover --views 4"
                                 " --image-size 640x480 --camera-model OPENCV_FISHEYE --camera-params 300,300.5,320.6,240.8,0.03,-0.01,0.002,-0.0003"
                                 " --supersample 2 --seed 1 --out " + dir);
  ASSERT_EQ(render.exit_code, 0) << render.err;
  synth::CornerTruth truth;
  std::string error;
  ASSERT_TRUE(synth::ReadCornerTruth(dir + "/corners.txt", &truth, &error)) << error;
  const CharucoSpec board = ParseTargetSpec("charuco:22x16:0.025:0.0175", &error)->charuco;
  ASSERT_EQ(truth.views.size(), 4u);
  const Eigen::Vector2d image_corners[4] = {{0, 0}, {640, 0}, {0, 480}, {640, 480}};
  for (size_t v = 0; v < 4; ++v) {
    CharucoDetection detection;
    DetectCharuco(cv::imread(dir + "/images/" + truth.views[v].name, cv::IMREAD_GRAYSCALE), board, &detection);
    // Partly visible, and detected up to its image corner.
    EXPECT_LT(truth.views[v].corners.size(), static_cast<size_t>(board.NumCorners())) << v;
    EXPECT_GE(detection.corner_ids.size(), 50u) << v;
    double nearest = 1e9;
    for (const Eigen::Vector2d& xy : detection.corners_px) nearest = std::min(nearest, (xy - image_corners[v]).norm());
    std::printf("cover view %zu: %zu of %d corners in view, %zu detected, nearest %.1f px from its image corner\n", v,
                truth.views[v].corners.size(), board.NumCorners(), detection.corner_ids.size(), nearest);
    EXPECT_LT(nearest, 80) << v;
  }
}

// The acceptance bar on a rendered NON-PLANAR target: mvg-render's
// builtin:charuco-cube (three 8x6-square faces, 105 corners) seen from 16
// views around the cube corner's diagonal, tilted up to 20 degrees (every
// face at an angle), through the OPENCV lens of the other tests. The
// detected ids and corners match corners.txt, the target geometry of
// lib/calib matches synth's, mvg-calibrate initializes by DLT and recovers
// the camera within the tolerances of the planar targets. A view of one face
// only (a plain ChArUco board with face 0's markers) is skipped by name.
TEST(MvgCalibrateOnMvgRender, CharucoCubeCalibratesByDlt) {
  const std::string dir = test::MakeTempDir();
  const std::string camera_flag = " --image-size 1280x960 --camera-model OPENCV --camera-params 1000,1002,645.3,478.2,-0.22,0.06,0.0008,-0.0005";
  const auto render = RunCommand(test::ToolPath("render") + " -q --scene builtin:charuco-cube --board charuco-cube:8x6:0.04:0.028"
                                 " --views 16 --supersample 3 --seed 6" + camera_flag + " --out " + dir);
  ASSERT_EQ(render.exit_code, 0) << render.err;
  const auto one_face = RunCommand(test::ToolPath("render") + " -q --scene builtin:charuco --board charuco:8x6:0.04:0.028"
                                   " --views 1 --supersample 2 --seed 6" + camera_flag + " --out " + dir + "/one_face");
  ASSERT_EQ(one_face.exit_code, 0) << one_face.err;
  RunCommand("cp " + dir + "/one_face/images/000001.png " + dir + "/images/zz_one_face.png");

  synth::CornerTruth truth;
  std::string error;
  ASSERT_TRUE(synth::ReadCornerTruth(dir + "/corners.txt", &truth, &error)) << error;
  const auto board = ParseTargetSpec("charuco-cube:8x6:0.04:0.028", &error);
  ASSERT_TRUE(board) << error;
  const CharucoCubeSpec cube = board->CharucoCube();
  ASSERT_EQ(truth.target.board.NumFaces(), CharucoCubeSpec::kNumFaces);
  const std::vector<Eigen::Vector3d> target = cube.CornerPoints(), rendered = truth.target.board.CornerPoints();
  ASSERT_EQ(target.size(), rendered.size());
  for (size_t k = 0; k < target.size(); ++k) EXPECT_LT((target[k] - rendered[k]).norm(), 1e-12) << k;
  ASSERT_EQ(truth.views.size(), 16u);
  const DetectionsAgainstTruth detected = CompareDetectionsWithTruth(
      truth, dir, cube.NumCorners(),
      [&](const cv::Mat& image, CharucoDetection* detection) { DetectCharucoCube(image, cube, detection); },
      "ChArUco cube");
  // Every view shows all three faces.
  for (size_t v = 0; v < detected.corner_ids.size(); ++v) {
    int faces_seen[CharucoCubeSpec::kNumFaces] = {0, 0, 0};
    for (int id : detected.corner_ids[v]) ++faces_seen[id / cube.face.NumCorners()];
    for (int f = 0; f < CharucoCubeSpec::kNumFaces; ++f) EXPECT_GT(faces_seen[f], 0) << truth.views[v].name << " face " << f;
  }

  const auto result = RunCommand(Calibrate() + " --images " + dir + "/images --board charuco-cube:8x6:0.04:0.028"
                                 " --camera-model OPENCV --out " + dir + "/cameras.txt --report " + dir + "/report.json");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::printf("%s", result.err.c_str());
  EXPECT_NE(result.err.find("16 views with a target, 1 skipped"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("skipped zz_one_face.png"), std::string::npos);
  EXPECT_NE(result.err.find("lie on one plane"), std::string::npos);
  EXPECT_NE(result.err.find("initialized by dlt"), std::string::npos);
  EXPECT_NE(test::ReadFile(dir + "/report.json").find("\"initialization\": \"dlt\""), std::string::npos);
  const Camera true_camera = ReadCamera(dir + "/gt/cameras.txt");
  ASSERT_EQ(true_camera.params, TrueOpenCV().params);
  ExpectAcceptance(true_camera, ReadCamera(dir + "/cameras.txt"), test::GridInsideHull(detected.seen_px, true_camera), 0.15);
}

}  // namespace
}  // namespace mvg
