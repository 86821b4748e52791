#include "lib/calib/calibrate.h"

#include <gtest/gtest.h>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lib/calib/charuco.h"
#include "lib/calib/chessboard.h"
#include "lib/calib/plots.h"
#include "lib/calib/target.h"
#include "tests/calib/synthetic_board.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

// Dense boards close up constrain the principal point best (sd about 0.3 px
// at 0.2 px noise with 20 views); detection uses a coarser, commoner board.
const ChessboardSpec kBoard{16, 12, 0.02};
const ChessboardSpec kDetectBoard{9, 6, 0.04};

Camera TrueOpenCV() {
  return Camera::Create(1, CameraModelId::kOpenCV, 1280, 960,
                        {1000, 1002, 645.3, 478.2, -0.22, 0.06, 0.0008, -0.0005});
}
Camera TrueFisheye() {
  return Camera::Create(1, CameraModelId::kOpenCVFisheye, 1280, 960,
                        {420, 421, 641.2, 481.7, 0.03, -0.01, 0.002, -0.0003});
}

CalibrationOptions OptionsFor(const Camera& camera) {
  CalibrationOptions options;
  options.model_id = camera.model_id;
  options.width = camera.width;
  options.height = camera.height;
  return options;
}

// The acceptance bar: focal within 0.1%, principal point within 0.5 px, and
// projection within max_projection_px of truth over the whole image,
// compared as mrcal does, up to the implied rotation (see
// MaxProjectionDifferencePx). With 0.2 px corner noise, 20 views leave about
// 0.3 px of principal-point uncertainty (the covariance says so, and OpenCV
// lands on the same numbers), and the extrapolated image corners differ by
// a few tenths of a pixel; the 0.1 px projection bar is met on rendered
// images, whose detection noise is about 0.05 px (tests/calib/mvg_calibrate_test.cc).
void ExpectNearTruth(const Camera& truth, const Camera& estimate, double max_projection_px) {
  EXPECT_NEAR(estimate.FocalLengthX(), truth.FocalLengthX(), 1e-3 * truth.FocalLengthX());
  EXPECT_NEAR(estimate.FocalLengthY(), truth.FocalLengthY(), 1e-3 * truth.FocalLengthY());
  EXPECT_NEAR(estimate.PrincipalPointX(), truth.PrincipalPointX(), 0.5);
  EXPECT_NEAR(estimate.PrincipalPointY(), truth.PrincipalPointY(), 0.5);
  EXPECT_LT(MaxProjectionDifferencePx(truth, estimate, 16, true), max_projection_px);
}

void PrintErrors(const char* what, const Camera& truth, const CalibrationResult& result) {
  std::printf("%s: RMS %.4f px; f err %.4f%% (sd %.3f px); pp err (%.3f, %.3f) px (sd %.3f, %.3f); "
              "max projection diff %.4f px (fitted rotation), %.4f px (literal)\n",
              what, result.rms_px, 100 * std::abs(result.camera.FocalLengthX() / truth.FocalLengthX() - 1),
              result.param_stddevs[0], result.camera.PrincipalPointX() - truth.PrincipalPointX(),
              result.camera.PrincipalPointY() - truth.PrincipalPointY(),
              result.param_stddevs[result.camera.NumFocalParams()],
              result.param_stddevs[result.camera.NumFocalParams() + 1],
              MaxProjectionDifferencePx(truth, result.camera, 16, true),
              MaxProjectionDifferencePx(truth, result.camera));
}

TEST(Calibrate, ExactDataRecoversTruthExactly) {
  auto rng = test::TestRng();
  const Camera truth = TrueOpenCV();
  std::vector<Rigid3d> poses;
  const auto views = test::SyntheticViews(rng, truth, kBoard, 10, 0.0, 0.4, 1.2, &poses);
  const CalibrationResult result = Calibrate(views, OptionsFor(truth));
  ASSERT_TRUE(result.success) << result.error;
  EXPECT_EQ(result.initialization, "zhang");
  EXPECT_LT(result.rms_px, 1e-6);
  for (size_t i = 0; i < truth.params.size(); ++i) {
    EXPECT_NEAR(result.camera.params[i], truth.params[i], 1e-6 * std::max(1.0, std::abs(truth.params[i]))) << i;
  }
  for (size_t v = 0; v < poses.size(); ++v) {
    EXPECT_LT(RotationErrorDeg(result.cams_from_target[v].rotation, poses[v].rotation), 1e-6);
    EXPECT_LT((result.cams_from_target[v].translation - poses[v].translation).norm(), 1e-8);
  }
  EXPECT_TRUE(result.rejected.empty());
}

TEST(Calibrate, OpenCVModelWithNoiseMeetsAcceptance) {
  auto rng = test::TestRng();
  const Camera truth = TrueOpenCV();
  std::vector<Rigid3d> poses;
  const auto views = test::SyntheticViews(rng, truth, kBoard, 20, 0.2, 0.25, 0.6, &poses);
  const CalibrationResult result = Calibrate(views, OptionsFor(truth));
  ASSERT_TRUE(result.success) << result.error;
  ExpectNearTruth(truth, result.camera, 0.5);
  // RMS of 2D Gaussian noise with sigma 0.2 px per axis is 0.2 * sqrt(2).
  EXPECT_NEAR(result.rms_px, 0.2 * std::sqrt(2.0), 0.02);
  // The standard deviations are honest: the truth is within 4 sigma.
  for (size_t i = 0; i < truth.params.size(); ++i) {
    ASSERT_GT(result.param_stddevs[i], 0) << i;
    EXPECT_LT(std::abs(result.camera.params[i] - truth.params[i]), 4 * result.param_stddevs[i]) << i;
  }
  PrintErrors("OPENCV, 20 views, 0.2 px noise", truth, result);
}

TEST(Calibrate, FisheyeModelWithNoiseMeetsAcceptance) {
  auto rng = test::TestRng();
  const Camera truth = TrueFisheye();
  std::vector<Rigid3d> poses;
  const auto views = test::SyntheticViews(rng, truth, kBoard, 20, 0.2, 0.15, 0.4, &poses);
  const CalibrationResult result = Calibrate(views, OptionsFor(truth));
  ASSERT_TRUE(result.success) << result.error;
  // The image corners of this lens are more than 90 degrees off the axis,
  // where no board in front of the camera can be: projection is compared
  // where the boards were seen (the whole-image number is printed).
  std::vector<Eigen::Vector2d> seen;
  for (const auto& view : views) seen.insert(seen.end(), view.points2D_px.begin(), view.points2D_px.end());
  const std::vector<Eigen::Vector2d> covered = test::GridInsideHull(seen, truth);
  EXPECT_GT(covered.size(), 3000u);
  EXPECT_NEAR(result.camera.FocalLengthX(), truth.FocalLengthX(), 1e-3 * truth.FocalLengthX());
  EXPECT_NEAR(result.camera.PrincipalPointX(), truth.PrincipalPointX(), 0.5);
  EXPECT_NEAR(result.camera.PrincipalPointY(), truth.PrincipalPointY(), 0.5);
  EXPECT_LT(MaxProjectionDifferencePx(truth, result.camera, covered, true), 0.5);
  std::printf("max projection diff where the boards were seen: %.4f px\n",
              MaxProjectionDifferencePx(truth, result.camera, covered, true));
  PrintErrors("OPENCV_FISHEYE, 20 views, 0.2 px noise", truth, result);
}

// Beside cv::calibrateCamera on the same corners: RMS equal within 1%, our
// parameters at least as close to the truth.
TEST(Calibrate, AgreesWithOpenCVCalibrateCamera) {
  auto rng = test::TestRng();
  const Camera truth = TrueOpenCV();
  std::vector<Rigid3d> poses;
  const auto views = test::SyntheticViews(rng, truth, kBoard, 20, 0.2, 0.25, 0.6, &poses);
  const CalibrationResult ours = Calibrate(views, OptionsFor(truth));
  ASSERT_TRUE(ours.success) << ours.error;
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const CalibrationView& view : views) {
    object_points.emplace_back();
    image_points.emplace_back();
    for (size_t k = 0; k < view.points2D_px.size(); ++k) {
      object_points.back().emplace_back(view.target_points[k].x(), view.target_points[k].y(), 0);
      // OpenCV's first pixel centre is (0, 0).
      image_points.back().emplace_back(view.points2D_px[k].x() - 0.5, view.points2D_px[k].y() - 0.5);
    }
  }
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  const double cv_rms = cv::calibrateCamera(object_points, image_points, cv::Size(1280, 960), K, dist, rvecs, tvecs,
                                            cv::CALIB_FIX_K3, cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-15));
  const Camera theirs = Camera::Create(
      1, CameraModelId::kOpenCV, 1280, 960,
      {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2) + 0.5, K.at<double>(1, 2) + 0.5,
       dist.at<double>(0), dist.at<double>(1), dist.at<double>(2), dist.at<double>(3)});
  EXPECT_NEAR(ours.rms_px, cv_rms, 0.01 * cv_rms);
  const double our_proj = MaxProjectionDifferencePx(truth, ours.camera, 16, true);
  const double their_proj = MaxProjectionDifferencePx(truth, theirs, 16, true);
  const double our_f = std::abs(ours.camera.FocalLengthX() - truth.FocalLengthX());
  const double their_f = std::abs(theirs.FocalLengthX() - truth.FocalLengthX());
  std::printf("RMS ours %.6f OpenCV %.6f; |f - f_true| ours %.4f OpenCV %.4f; max proj diff ours %.4f OpenCV %.4f\n",
              ours.rms_px, cv_rms, our_f, their_f, our_proj, their_proj);
  // Both minimize the same cost and ours reaches a cost at least as low. On
  // one noisy data set either minimum can happen to lie nearer the truth, so
  // "at least as close" is asserted to within a quarter of the parameter's
  // standard deviation, and the two solutions agree to within one.
  EXPECT_LE(ours.rms_px, cv_rms * (1 + 1e-9));
  EXPECT_LE(our_f, their_f + 0.25 * ours.param_stddevs[0]);
  EXPECT_LT(std::abs(ours.camera.FocalLengthX() - theirs.FocalLengthX()), ours.param_stddevs[0]);
  EXPECT_LT(std::abs(ours.camera.PrincipalPointX() - theirs.PrincipalPointX()), ours.param_stddevs[2]);
  EXPECT_LE(our_proj, their_proj + 0.05);
}

// The same beside cv::aruco::calibrateCameraCharuco on partly visible
// ChArUco boards that reach the whole image (ids and corners, 0.2 px noise).
TEST(Calibrate, AgreesWithOpenCVCalibrateCameraCharuco) {
  auto rng = test::TestRng();
  const Camera truth = TrueOpenCV();
  std::string error;
  const CharucoSpec board = ParseTargetSpec("charuco:22x16:0.025:0.0175:DICT_5X5_250", &error)->charuco;
  const std::vector<Eigen::Vector3d> targets = board.CornerPoints();
  std::normal_distribution<double> noise(0, 0.2);
  std::vector<CalibrationView> views;
  std::vector<std::vector<int>> ids;
  std::vector<std::vector<cv::Point2f>> corners;
  for (const Rigid3d& pose : test::CoveringCharucoPoses(rng, truth, board, 20, 0.4, 0.9, 4, 50, 100, 20, 60)) {
    CalibrationView view;
    ids.emplace_back();
    corners.emplace_back();
    for (int k : test::VisibleCorners(truth, targets, pose, 4)) {
      const Eigen::Vector2d xy = *truth.ImgFromCam(pose * targets[k]) + test::DrawVector2(noise, rng);
      view.points2D_px.push_back(xy);
      view.target_points.push_back(targets[k]);
      ids.back().push_back(k);
      corners.back().emplace_back(xy.x() - 0.5, xy.y() - 0.5);  // OpenCV's first pixel centre is (0, 0).
    }
    views.push_back(view);
  }
  const CalibrationResult ours = Calibrate(views, OptionsFor(truth));
  ASSERT_TRUE(ours.success) << ours.error;
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  const double cv_rms = cv::aruco::calibrateCameraCharuco(
      corners, ids,
      cv::aruco::CharucoBoard::create(board.squares_x, board.squares_y, board.square, board.marker,
                                      cv::aruco::getPredefinedDictionary(board.dictionary)),
      cv::Size(1280, 960), K, dist, rvecs, tvecs, cv::CALIB_FIX_K3,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-15));
  const Camera theirs = Camera::Create(
      1, CameraModelId::kOpenCV, 1280, 960,
      {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2) + 0.5, K.at<double>(1, 2) + 0.5,
       dist.at<double>(0), dist.at<double>(1), dist.at<double>(2), dist.at<double>(3)});
  const double our_proj = MaxProjectionDifferencePx(truth, ours.camera, 16, true);
  const double their_proj = MaxProjectionDifferencePx(truth, theirs, 16, true);
  const double our_f = std::abs(ours.camera.FocalLengthX() - truth.FocalLengthX());
  const double their_f = std::abs(theirs.FocalLengthX() - truth.FocalLengthX());
  std::printf("ChArUco, %zu views: RMS ours %.6f OpenCV %.6f; |f - f_true| ours %.4f OpenCV %.4f; max proj diff "
              "ours %.4f OpenCV %.4f (whole image, fitted rotation)\n",
              views.size(), ours.rms_px, cv_rms, our_f, their_f, our_proj, their_proj);
  EXPECT_NEAR(ours.rms_px, cv_rms, 0.01 * cv_rms);
  EXPECT_LE(ours.rms_px, cv_rms * (1 + 1e-9));
  EXPECT_LE(our_f, their_f + 0.25 * ours.param_stddevs[0]);
  EXPECT_LT(std::abs(ours.camera.PrincipalPointX() - theirs.PrincipalPointX()), ours.param_stddevs[2]);
  EXPECT_LE(our_proj, their_proj + 0.05);
  PrintErrors("OPENCV, ChArUco, 20 views, 0.2 px noise", truth, ours);
}

TEST(Calibrate, RejectsOutlyingCornersAndReportsThem) {
  auto rng = test::TestRng();
  const Camera truth = TrueOpenCV();
  std::vector<Rigid3d> poses;
  auto views = test::SyntheticViews(rng, truth, kBoard, 15, 0.1, 0.25, 0.6, &poses);
  const std::vector<std::pair<size_t, size_t>> corrupted = {{0, 3}, {4, 17}, {9, 40}, {12, 53}};
  for (const auto& [v, k] : corrupted) views[v].points2D_px[k] += Eigen::Vector2d(4.0, -3.0);
  const CalibrationResult result = Calibrate(views, OptionsFor(truth));
  ASSERT_TRUE(result.success) << result.error;
  ASSERT_EQ(result.rejected.size(), corrupted.size());
  for (size_t i = 0; i < corrupted.size(); ++i) {
    EXPECT_EQ(result.rejected[i].view, corrupted[i].first);
    EXPECT_EQ(result.rejected[i].index, corrupted[i].second);
    EXPECT_NEAR(result.rejected[i].residual_px, 5.0, 0.5);
  }
  ExpectNearTruth(truth, result.camera, 0.5);
}

TEST(Calibrate, FixedParametersStayFixed) {
  auto rng = test::TestRng();
  const Camera truth = Camera::Create(1, CameraModelId::kOpenCV, 1280, 960, {1000, 1000, 640, 480, -0.2, 0.05, 0, 0});
  std::vector<Rigid3d> poses;
  const auto views = test::SyntheticViews(rng, truth, kBoard, 12, 0.1, 0.25, 0.6, &poses);
  CalibrationOptions options = OptionsFor(truth);
  options.zero_tangential = true;
  options.fix_principal_point = true;
  options.fix_aspect_ratio = true;
  const CalibrationResult result = Calibrate(views, options);
  ASSERT_TRUE(result.success) << result.error;
  EXPECT_EQ(result.camera.params[6], 0.0);
  EXPECT_EQ(result.camera.params[7], 0.0);
  EXPECT_EQ(result.camera.PrincipalPointX(), 640.0);
  EXPECT_EQ(result.camera.PrincipalPointY(), 480.0);
  EXPECT_EQ(result.param_stddevs[6], 0.0);
  EXPECT_EQ(result.param_stddevs[2], 0.0);
  EXPECT_EQ(result.camera.FocalLengthX(), result.camera.FocalLengthY());
  ExpectNearTruth(truth, result.camera, 0.5);
}

TEST(Calibrate, EveryModelFitsItsOwnData) {
  auto rng = test::TestRng();
  for (const Camera& truth :
       {Camera::Create(1, CameraModelId::kSimplePinhole, 800, 600, {700, 400.5, 299.5}),
        Camera::Create(1, CameraModelId::kPinhole, 800, 600, {700, 705, 410, 290}),
        Camera::Create(1, CameraModelId::kSimpleRadial, 800, 600, {700, 400, 300, -0.1}),
        Camera::Create(1, CameraModelId::kRadial, 800, 600, {700, 400, 300, -0.15, 0.04}),
        Camera::Create(1, CameraModelId::kFullOpenCV, 800, 600,
                       {700, 705, 410, 290, -0.2, 0.05, 0.0005, -0.0003, -0.003, 0.01, 0.001, 0.0})}) {
    std::vector<Rigid3d> poses;
    const auto views = test::SyntheticViews(rng, truth, kBoard, 12, 0.05, 0.2, 0.5, &poses);
    const CalibrationResult result = Calibrate(views, OptionsFor(truth));
    ASSERT_TRUE(result.success) << truth.ModelName() << ": " << result.error;
    PrintErrors(truth.ModelName().c_str(), truth, result);
    // The fit reaches the noise floor: RMS = 0.05 sqrt(2) px.
    EXPECT_NEAR(result.rms_px, 0.05 * std::sqrt(2.0), 0.01) << truth.ModelName();
    if (truth.model_id == CameraModelId::kFullOpenCV) {
      // The rational model's numerator and denominator trade off: where the
      // boards reach it matches the truth (the RMS above), but it is not
      // identifiable from such data and extrapolates to the image corners
      // arbitrarily, as OpenCV's CALIB_RATIONAL_MODEL does.
      continue;
    }
    EXPECT_NEAR(result.camera.MeanFocalLength(), truth.MeanFocalLength(), 1e-3 * truth.MeanFocalLength())
        << truth.ModelName();
    EXPECT_LT(MaxProjectionDifferencePx(truth, result.camera, 16, true), 0.1) << truth.ModelName();
  }
}

TEST(Calibrate, DegenerateSetsAreClearErrors) {
  auto rng = test::TestRng();
  const Camera truth = TrueOpenCV();
  std::vector<Rigid3d> poses;
  auto views = test::SyntheticViews(rng, truth, kBoard, 2, 0.1, 0.4, 1.2, &poses);
  CalibrationResult result = Calibrate(views, OptionsFor(truth));
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.error.find("at least 3 views"), std::string::npos) << result.error;
  // All boards parallel to each other: pure translations of one pose.
  views.clear();
  const Rigid3d base(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.16, -0.1, 0.8));
  for (int v = 0; v < 6; ++v) {
    const Rigid3d pose(base.rotation, base.translation + Eigen::Vector3d(0.03 * v, -0.02 * v, 0.05 * v));
    CalibrationView view;
    view.name = "parallel_" + std::to_string(v);
    view.target_points = kBoard.CornerPoints();
    for (const auto& X : view.target_points) view.points2D_px.push_back(*truth.ImgFromCam(pose * X));
    views.push_back(view);
  }
  result = Calibrate(views, OptionsFor(truth));
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.error.find("degenerate"), std::string::npos) << result.error;
  // Too few points and non-finite input.
  views = test::SyntheticViews(rng, truth, kBoard, 5, 0.1, 0.4, 1.2, &poses);
  views[2].points2D_px.resize(3);
  views[2].target_points.resize(3);
  result = Calibrate(views, OptionsFor(truth));
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.error.find("fewer than the 4 needed"), std::string::npos) << result.error;
  views = test::SyntheticViews(rng, truth, kBoard, 5, 0.1, 0.4, 1.2, &poses);
  views[1].points2D_px[0].x() = std::numeric_limits<double>::quiet_NaN();
  result = Calibrate(views, OptionsFor(truth));
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.error.find("not finite"), std::string::npos) << result.error;
}

// Invalid options are a programmer error (tools check user input first):
// Check(), and Calibrate before any work, throw naming the field.
TEST(Calibrate, InvalidOptionsThrowNamingTheField) {
  const Camera truth = TrueOpenCV();
  const auto expect_throw = [](const CalibrationOptions& options, const std::string& field) {
    try {
      options.Check();
      ADD_FAILURE() << "no exception for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).find("CalibrationOptions: " + field + " must"), 0u) << e.what();
    }
  };
  EXPECT_NO_THROW(OptionsFor(truth).Check());
  CalibrationOptions options = OptionsFor(truth);
  options.height = 0;
  expect_throw(options, "height");
  options = OptionsFor(truth);
  options.outlier_threshold_px = -1;
  expect_throw(options, "outlier_threshold_px");
  options = OptionsFor(truth);
  options.max_outlier_rounds = -1;
  expect_throw(options, "max_outlier_rounds");
  options = OptionsFor(truth);
  options.max_iterations = 0;
  expect_throw(options, "max_iterations");
  auto rng = test::TestRng();
  std::vector<Rigid3d> poses;
  const auto views = test::SyntheticViews(rng, truth, kBoard, 5, 0.1, 0.4, 1.2, &poses);
  options = OptionsFor(truth);
  options.width = 0;
  EXPECT_THROW(Calibrate(views, options), std::invalid_argument);
}

// Non-planar target: two perpendicular boards (an open box corner) seen in
// a few views; DLT initializes and the refinement recovers K, R, t.
TEST(Calibrate, DltPathRecoversIntrinsicsAndPoses) {
  auto rng = test::TestRng();
  const Camera truth = Camera::Create(1, CameraModelId::kOpenCV, 1280, 960,
                                      {1000, 1002, 645.3, 478.2, -0.05, 0.01, 0.0003, -0.0002});
  // Three perpendicular boards (the inside of a cube's corner), 10 x 10
  // points each, 3 cm apart.
  std::vector<Eigen::Vector3d> target;
  for (int i = 1; i <= 10; ++i) {
    for (int j = 1; j <= 10; ++j) {
      target.emplace_back(0.03 * i, 0.03 * j, 0);
      target.emplace_back(0, 0.03 * j, 0.03 * i);
      target.emplace_back(0.03 * i, 0, 0.03 * j);
    }
  }
  std::normal_distribution<double> noise(0, 0.2);
  std::vector<CalibrationView> views;
  std::vector<Rigid3d> poses;
  for (int v = 0; v < 10; ++v) {
    // Look into the corner along directions near the cube's diagonal.
    const Eigen::Vector3d direction =
        (Eigen::Vector3d(1, 1, 1) + 0.25 * Eigen::Vector3d(std::cos(v), std::sin(1.7 * v), std::cos(2.3 * v))).normalized();
    const Eigen::Vector3d center_in_target = (0.75 + 0.03 * (v % 3)) * direction;
    const Eigen::Vector3d look_at(0.12, 0.12, 0.12);
    const Eigen::Vector3d z = (look_at - center_in_target).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d(0.3 * std::sin(v), 1, 0.2).normalized()).normalized();
    Eigen::Matrix3d target_from_cam_rotation;
    target_from_cam_rotation << x, z.cross(x), z;
    const Rigid3d cam_from_target = Rigid3d(target_from_cam_rotation, center_in_target).Inverse();
    poses.push_back(cam_from_target);
    CalibrationView view;
    view.name = "box_" + std::to_string(v);
    for (const auto& X : target) {
      const auto xy = truth.ImgFromCam(cam_from_target * X);
      if (!xy || xy->x() < 0 || xy->y() < 0 || xy->x() > 1280 || xy->y() > 960) continue;
      view.target_points.push_back(X);
      view.points2D_px.push_back(*xy + test::DrawVector2(noise, rng));
    }
    views.push_back(view);
  }
  for (const auto& view : views) ASSERT_GT(view.points2D_px.size(), 250u);
  const CalibrationResult result = Calibrate(views, OptionsFor(truth));
  ASSERT_TRUE(result.success) << result.error;
  EXPECT_EQ(result.initialization, "dlt");
  PrintErrors("DLT, OPENCV", truth, result);
  ExpectNearTruth(truth, result.camera, 0.5);
  for (size_t v = 0; v < poses.size(); ++v) {
    EXPECT_LT(RotationErrorDeg(result.cams_from_target[v].rotation, poses[v].rotation), 0.1);
    EXPECT_LT((result.cams_from_target[v].translation - poses[v].translation).norm(), 2e-3);
  }
}

TEST(BoardSpec, ParsesAndRejects) {
  std::string error;
  const auto spec = ParseBoardSpec("chessboard:9x6:0.025", &error);
  ASSERT_TRUE(spec) << error;
  EXPECT_EQ(spec->cols, 9);
  EXPECT_EQ(spec->rows, 6);
  EXPECT_EQ(spec->square, 0.025);
  const auto points = spec->CornerPoints();
  ASSERT_EQ(points.size(), 54u);
  EXPECT_EQ(points[1], Eigen::Vector3d(0.025, 0, 0));  // OpenCV's row-major order.
  EXPECT_EQ(points[9], Eigen::Vector3d(0, 0.025, 0));
  for (const char* bad : {"chessboard:9x6", "chess:9x6:0.1", "chessboard:9by6:0.1", "chessboard:1x6:0.1",
                          "chessboard:9x6:-1", "chessboard:9x6:abc", "chessboard:x6:0.1"}) {
    EXPECT_FALSE(ParseBoardSpec(bad, &error)) << bad;
    EXPECT_FALSE(error.empty());
  }
}

// Detection on rasterized images: corners within 0.1 px of the exact truth
// after the OpenCV-to-COLMAP pixel conversion, in a stable order.
TEST(DetectChessboard, FindsCornersWithinATenthOfAPixel) {
  auto rng = test::TestRng();
  const Camera camera = Camera::Create(1, CameraModelId::kOpenCV, 640, 480, {520, 521, 322.2, 239.1, -0.15, 0.03, 0, 0});
  const test::BoardRasterizer rasterizer(camera, 4);
  double max_error = 0;
  for (int v = 0; v < 4; ++v) {
    const Rigid3d pose = test::RandomBoardPose(rng, camera, kDetectBoard, 0.45, 0.9, 40, 40);
    const cv::Mat image = rasterizer.Render(kDetectBoard, pose);
    std::vector<Eigen::Vector2d> corners;
    ASSERT_TRUE(DetectChessboard(image, kDetectBoard, &corners)) << "view " << v;
    const auto target = kDetectBoard.CornerPoints();
    // The detector may label the board rotated by 180 degrees (a symmetric
    // relabelling); compare against whichever order the truth takes.
    std::vector<Eigen::Vector2d> truth;
    for (const auto& X : target) truth.push_back(*camera.ImgFromCam(pose * X));
    if ((corners.front() - truth.front()).norm() > (corners.front() - truth.back()).norm()) {
      std::reverse(truth.begin(), truth.end());
    }
    double sum = 0;
    for (size_t k = 0; k < corners.size(); ++k) {
      max_error = std::max(max_error, (corners[k] - truth[k]).norm());
      sum += (corners[k] - truth[k]).squaredNorm();
    }
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (size_t k = 0; k < corners.size(); ++k) mean += (corners[k] - truth[k]) / corners.size();
    EXPECT_LT(std::sqrt(sum / corners.size()), 0.1);
    std::printf("view %d: RMS corner error %.4f px, mean (%.4f, %.4f), tilt %.1f deg\n", v, std::sqrt(sum / corners.size()),
                mean.x(), mean.y(), AngleBetweenDeg(pose.rotation * Eigen::Vector3d::UnitZ(), pose * Eigen::Vector3d(0.16, 0.12, 0)));
    // Stable order: the first corner is nearer the top-left than the last.
    EXPECT_LT(corners.front().sum(), corners.back().sum());
  }
  std::printf("max corner error %.4f px\n", max_error);
  EXPECT_LT(max_error, 0.15);
  // No board: not found, no corners.
  std::vector<Eigen::Vector2d> corners;
  EXPECT_FALSE(DetectChessboard(cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), kBoard, &corners));
  EXPECT_TRUE(corners.empty());
}

TEST(BoardSpec, ParsesCharucoAndRejects) {
  std::string error;
  const auto spec = ParseTargetSpec("charuco:12x9:0.03:0.021", &error);
  ASSERT_TRUE(spec) << error;
  ASSERT_EQ(spec->kind, BoardSpec::Kind::kCharuco);
  // COLS and ROWS count squares: 11 x 8 inner corners.
  EXPECT_EQ(spec->charuco.squares_x, 12);
  EXPECT_EQ(spec->charuco.squares_y, 9);
  EXPECT_EQ(spec->charuco.NumCorners(), 88);
  EXPECT_EQ(spec->charuco.NumMarkers(), 54);
  EXPECT_EQ(spec->charuco.dictionary_name, "DICT_5X5_250");
  const auto points = spec->charuco.CornerPoints();
  EXPECT_EQ(points[1], Eigen::Vector3d(0.03, 0, 0));
  EXPECT_EQ(points[11], Eigen::Vector3d(0, 0.03, 0));
  const auto with_dict = ParseTargetSpec("charuco:5x7:0.04:0.03:4x4_50", &error);
  ASSERT_TRUE(with_dict) << error;
  EXPECT_EQ(with_dict->charuco.dictionary_name, "DICT_4X4_50");
  EXPECT_EQ(with_dict->charuco.dictionary, 0);
  // The chessboard's meaning is unchanged: inner corners.
  const auto chessboard = ParseTargetSpec("chessboard:9x6:0.025", &error);
  ASSERT_TRUE(chessboard) << error;
  EXPECT_EQ(chessboard->kind, BoardSpec::Kind::kChessboard);
  EXPECT_EQ(chessboard->chessboard.NumCorners(), 54);
  for (const char* bad : {"charuco:12x9:0.03", "charuco:12x9:0.03:0.04", "charuco:2x9:0.03:0.02",
                          "charuco:12x9:0.03:0.02:DICT_9X9_1", "charuco:12x9:0.03:0.02:4X4_50", "charuco:12by9:0.03:0.02",
                          "aruco:12x9:0.03:0.02", "charuco:12x9:-0.03:0.02:4X4_50:extra"}) {
    EXPECT_FALSE(ParseTargetSpec(bad, &error)) << bad;
    EXPECT_FALSE(error.empty());
  }
  EXPECT_FALSE(ParseTargetSpec("charuco:12x9:0.03:0.02:4X4_50", &error));
  EXPECT_NE(error.find("needs 54 markers, DICT_4X4_50 has 50"), std::string::npos) << error;
}

TEST(BoardSpec, ParsesCharucoCubeAndRejects) {
  std::string error;
  const auto spec = ParseTargetSpec("charuco-cube:8x6:0.04:0.028", &error);
  ASSERT_TRUE(spec) << error;
  ASSERT_EQ(spec->kind, BoardSpec::Kind::kCharucoCube);
  const CharucoCubeSpec cube = spec->CharucoCube();
  EXPECT_EQ(cube.face.squares_x, 8);
  EXPECT_EQ(cube.face.squares_y, 6);
  EXPECT_EQ(cube.face.dictionary_name, "DICT_5X5_250");
  EXPECT_EQ(spec->charuco.squares_x, 8);
  EXPECT_EQ(cube.NumCorners(), 3 * 35);
  EXPECT_EQ(cube.NumMarkers(), 3 * 24);
  EXPECT_NE(spec->Describe().find("ChArUco cube of 3 faces of 8x6 squares"), std::string::npos) << spec->Describe();
  // Face f lies in the plane n_f = 0 (z, x, y), inside the positive octant,
  // its board frame's z into the wall (toward -n_f), every map a rotation;
  // corner ids run face after face, and no two corners coincide.
  const std::vector<Eigen::Vector3d> points = spec->CornerPoints();
  ASSERT_EQ(points.size(), 105u);
  for (int f = 0; f < 3; ++f) {
    const Rigid3d target_from_face = cube.TargetFromFace(f);
    const int normal_axis = (f + 2) % 3;
    EXPECT_NEAR(target_from_face.rotation.toRotationMatrix().determinant(), 1, 1e-12);
    EXPECT_NEAR((target_from_face.rotation * Eigen::Vector3d::UnitZ() + Eigen::Vector3d::Unit(normal_axis)).norm(), 0, 1e-12);
    for (int k = 0; k < 35; ++k) {
      const Eigen::Vector3d& X = points[f * 35 + k];
      EXPECT_EQ(X[normal_axis], 0) << f << " " << k;
      // A square of white margin and one of board from the shared edges.
      EXPECT_GE(X[f], 0.08) << f << " " << k;
      EXPECT_GE(X[(f + 1) % 3], 0.08) << f << " " << k;
    }
    EXPECT_LT((points[f * 35] - target_from_face * Eigen::Vector3d::Zero()).norm(), 1e-12);
    EXPECT_LT((points[f * 35 + 1] - target_from_face * Eigen::Vector3d(0.04, 0, 0)).norm(), 1e-12);
  }
  for (size_t a = 0; a < points.size(); ++a) {
    for (size_t b = a + 1; b < points.size(); ++b) EXPECT_GT((points[a] - points[b]).norm(), 0.039) << a << " " << b;
  }
  EXPECT_FALSE(PointsSpanSpace({points.begin(), points.begin() + 35}, 0.02));
  EXPECT_TRUE(PointsSpanSpace({points.begin() + 30, points.begin() + 40}, 0.02));
  // 3 x 24 = 72 markers fit DICT_4X4_100 but not DICT_4X4_50, though one face would.
  EXPECT_TRUE(ParseTargetSpec("charuco-cube:8x6:0.04:0.028:4X4_100", &error)) << error;
  EXPECT_TRUE(ParseTargetSpec("charuco:8x6:0.04:0.028:4X4_50", &error)) << error;
  EXPECT_FALSE(ParseTargetSpec("charuco-cube:8x6:0.04:0.028:4X4_50", &error));
  EXPECT_NE(error.find("a ChArUco cube of 3 8x6 faces needs 72 markers, DICT_4X4_50 has 50"), std::string::npos) << error;
  for (const auto& [bad, fragment] : std::vector<std::pair<std::string, std::string>>{
           {"charuco-cube:8x6:0.04", "expected charuco-cube:COLSxROWS:SQUARE:MARKER[:DICT]"},
           {"charuco-cube:8by6:0.04:0.028", "expected charuco-cube:COLSxROWS:SQUARE:MARKER[:DICT]"},
           {"charuco-cube:8x6:0.04:0.028:5X5_250:extra", "expected charuco-cube:"},
           {"charuco-cube:2x6:0.04:0.028", "at least 3x3 squares"},
           {"charuco-cube:8x6:0:0.028", "square size must be positive"},
           {"charuco-cube:8x6:0.04:0.05", "marker size must be positive and smaller than the square"},
           {"charuco-cube:8x6:0.04:0.028:DICT_9X9_1", "unknown ArUco dictionary 'DICT_9X9_1'"},
           {"cube:8x6:0.04:0.028", "charuco-cube:COLSxROWS:SQUARE:MARKER[:DICT]"}}) {
    EXPECT_FALSE(ParseTargetSpec(bad, &error)) << bad;
    EXPECT_NE(error.find(fragment), std::string::npos) << bad << ": " << error;
  }
  CharucoDetection detection;
  EXPECT_EQ(DetectCharucoCube(cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), cube, &detection), 0);
}

// ChArUco detection on rasterized images of partly visible boards: every
// corner found has the id of the truth's corner at that place, within a
// tenth of a pixel, and a view of a board mostly out of the image still
// gives the corners it shows.
TEST(DetectCharuco, FindsCornersOfPartlyVisibleBoardsWithinATenthOfAPixel) {
  auto rng = test::TestRng();
  const Camera camera = Camera::Create(1, CameraModelId::kOpenCV, 640, 480, {520, 521, 322.2, 239.1, -0.15, 0.03, 0, 0});
  std::string error;
  const CharucoSpec board = ParseTargetSpec("charuco:10x8:0.04:0.028", &error)->charuco;
  const cv::Mat texture = DrawCharucoBoard(board, 60);
  const test::BoardRasterizer rasterizer(camera, 4);
  const auto targets = board.CornerPoints();
  const std::vector<Rigid3d> poses = test::CoveringCharucoPoses(rng, camera, board, 10, 0.35, 0.7, 4, 60);
  double max_error = 0, sum = 0;
  size_t count = 0, partial_views = 0;
  for (size_t v = 0; v < poses.size(); ++v) {
    CharucoDetection detection;
    const int found = DetectCharuco(rasterizer.Render(board, texture, poses[v]), board, &detection);
    const size_t visible = test::VisibleCorners(camera, targets, poses[v], 4).size();
    EXPECT_GE(found, 4) << "view " << v;
    // Most of what is visible is found (corners next to a marker cut by the
    // image border are not).
    EXPECT_GE(found, 0.5 * visible) << "view " << v;
    partial_views += visible < targets.size();
    ASSERT_EQ(detection.corner_ids.size(), detection.corners_px.size());
    for (size_t k = 0; k < detection.corner_ids.size(); ++k) {
      if (k > 0) {
        EXPECT_LT(detection.corner_ids[k - 1], detection.corner_ids[k]);
      }
      const Eigen::Vector2d truth = *camera.ImgFromCam(poses[v] * targets[detection.corner_ids[k]]);
      const double error_px = (detection.corners_px[k] - truth).norm();
      max_error = std::max(max_error, error_px);
      sum += error_px * error_px;
      ++count;
    }
  }
  const double rms = std::sqrt(sum / std::max<size_t>(1, count));
  std::printf("ChArUco: %zu corners in %zu views (%zu partly visible), RMS corner error %.4f px, max %.4f px\n", count,
              poses.size(), partial_views, rms, max_error);
  EXPECT_GE(partial_views, 8u);
  EXPECT_LT(rms, 0.1);
  EXPECT_LT(max_error, 0.25);
  // No board: no markers, no corners.
  CharucoDetection detection;
  EXPECT_EQ(DetectCharuco(cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), board, &detection), 0);
  EXPECT_TRUE(detection.corner_ids.empty());
}

TEST(PointsSpanPlane, CollinearCornersDoNot) {
  const std::vector<Eigen::Vector3d> row = {{0, 0, 0}, {0.03, 0, 0}, {0.06, 0, 0}, {0.09, 0, 0}};
  EXPECT_FALSE(PointsSpanPlane(row, 0.015));
  std::vector<Eigen::Vector3d> diagonal = {{0, 0, 0}, {0.03, 0.03, 0}, {0.06, 0.06, 0}, {0.09, 0.09, 0}};
  EXPECT_FALSE(PointsSpanPlane(diagonal, 0.015));
  diagonal.emplace_back(0.03, 0, 0);
  EXPECT_TRUE(PointsSpanPlane(diagonal, 0.015));
}

// A camera with next to no distortion: the arrows are drawn at true length
// (the magnification that would make them visible overflowed an int; UBSan
// caught it under clang), and one with distortion is magnified as before.
TEST(DistortionPlot, NearlyPinholeCameraIsDrawnWithoutOverflow) {
  const std::string dir = test::MakeTempDir();
  for (const double k1 : {1e-13, 0.0, -0.2}) {
    SCOPED_TRACE("k1 = " + std::to_string(k1));
    const Camera camera =
        Camera::Create(1, CameraModelId::kOpenCV, 640, 480, {500, 500, 320, 240, k1, 0, 0, 0});
    const std::string path = dir + "/distortion.png";
    std::string error;
    ASSERT_TRUE(WriteDistortionPlot(path, camera, &error)) << error;
    const cv::Mat image = cv::imread(path);
    ASSERT_FALSE(image.empty());
    EXPECT_GT(image.cols, 0);
  }
}

}  // namespace
}  // namespace mvg
