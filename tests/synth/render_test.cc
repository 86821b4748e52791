// The rig tells the truth: GL's projection equals ImgFromCam, OpenCV finds the
// chessboard corners where corners.txt says they are (pinhole and distorted),
// the builtin scene is rich in SIFT features.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <numeric>

#include "synth/dataset.h"
#include "synth/ground_truth.h"
#include "synth/procedural.h"
#include "synth/trajectory.h"
#include "synth/view_renderer.h"
#include "tests/synth/synth_test_util.h"
#include "tests/test_util.h"

namespace mvg::synth {
namespace {

using mvg::test::TestRng;
using mvg::test::Uniform;
using synth::test::SharedGl;

// Window coordinates of a camera-frame point through PinholeClipFromCam and
// GL's viewport transform, converted to COLMAP pixels (y flipped).
TEST(GlProjection, WindowPositionEqualsImgFromCam) {
  std::mt19937_64 rng = TestRng();
  for (int trial = 0; trial < 1000; ++trial) {
    PinholeView view;
    view.width = static_cast<int>(Uniform(rng, 100, 3000));
    view.height = static_cast<int>(Uniform(rng, 100, 3000));
    view.fx = Uniform(rng, 100, 3000);
    view.fy = Uniform(rng, 100, 3000);
    view.cx = Uniform(rng, 0, view.width);
    view.cy = Uniform(rng, 0, view.height);
    view.near_z = 0.01;
    view.far_z = 100;
    const Camera camera = Camera::Create(1, CameraModelId::kPinhole, view.width, view.height,
                                         {view.fx, view.fy, view.cx, view.cy});
    const Eigen::Vector3d point = mvg::test::UniformVector3(rng, {-5, -5, 0.1}, {5, 5, 50});
    double m[16];
    PinholeClipFromCam(view, m);
    const Eigen::Map<const Eigen::Matrix4d> clip_from_cam(m);
    const Eigen::Vector4d clip = clip_from_cam * point.homogeneous();
    const Eigen::Vector3d ndc = clip.head<3>() / clip.w();
    const double window_x = (ndc.x() + 1) / 2 * view.width;
    const double window_y = (ndc.y() + 1) / 2 * view.height;  // From the bottom.
    const Eigen::Vector2d expected = *camera.ImgFromCam(point);
    EXPECT_NEAR(window_x, expected.x(), 1e-9 * view.width);
    EXPECT_NEAR(view.height - window_y, expected.y(), 1e-9 * view.height);
    EXPECT_GE(ndc.z(), 0);  // Reversed depth in [0, 1] between the planes.
    EXPECT_LE(ndc.z(), 1);
  }
}

// A single bright quad covering exactly the pixel rectangle [8, 12] x [4, 6]
// of a 20x10 image must light exactly those pixels: the rendered position
// follows COLMAP's convention, top row first.
TEST(GlProjection, PixelRectangleLandsOnItsPixels) {
  Scene scene;
  scene.name = "quad";
  scene.background = Eigen::Vector3f::Zero();
  Mesh mesh;
  const double z = 2, f = 10, cx = 10, cy = 5;
  const auto to_cam = [&](double x, double y) { return Eigen::Vector3f(float((x - cx) * z / f), float((y - cy) * z / f), float(z)); };
  mesh.positions_in_world = {to_cam(8, 4), to_cam(12, 4), to_cam(12, 6), to_cam(8, 6)};
  mesh.indices = {0, 1, 2, 0, 2, 3};
  scene.meshes.push_back(mesh);
  GlRenderer& gl = SharedGl();
  std::string error;
  ASSERT_TRUE(gl.Upload(scene, &error)) << error;
  PinholeView view;
  view.width = 20;
  view.height = 10;
  view.fx = view.fy = f;
  view.cx = cx;
  view.cy = cy;
  view.near_z = 0.1;
  view.far_z = 10;
  RenderBuffers buffers;
  ASSERT_TRUE(gl.Render(view, RenderSettings(), &buffers, &error)) << error;
  for (int row = 0; row < 10; ++row) {
    for (int col = 0; col < 20; ++col) {
      const bool inside = col >= 8 && col < 12 && row >= 4 && row < 6;
      const size_t p = static_cast<size_t>(row) * 20 + col;
      EXPECT_EQ(buffers.rgb[p * 3], inside ? 255 : 0) << "col " << col << " row " << row;
      EXPECT_EQ(buffers.triangle[p] != 0, inside) << "col " << col << " row " << row;
    }
  }
}

struct CornerCase {
  const char* name;
  CameraModelId model;
  std::vector<double> params;
};

// An independent, analytic rendering of the chessboard scene at the pixels of
// every `row_step`-th row: each pixel is the mean of s x s samples whose rays
// (CamFromImg) are intersected with the board plane in double precision.
std::vector<double> AnalyticChessboardRows(const Scene& scene, const Camera& camera, const Rigid3d& cam_from_world,
                                           int s, int row_step) {
  const PlacedTarget& target = *scene.target;
  const double sq = target.board.Square();
  const Rigid3d target_from_cam = (cam_from_world * target.target_from_world.Inverse()).Inverse();
  const Eigen::Vector3f bg = scene.background * 255.f;
  const double background = (0.299 * bg.x() + 0.587 * bg.y() + 0.114 * bg.z());
  std::vector<double> grey;
  for (int row = 0; row < static_cast<int>(camera.height); row += row_step) {
    for (int col = 0; col < static_cast<int>(camera.width); ++col) {
      double sum = 0;
      for (int b = 0; b < s; ++b) {
        for (int a = 0; a < s; ++a) {
          const Eigen::Vector3d ray = camera.CamFromImg(Eigen::Vector2d(col + (a + 0.5) / s, row + (b + 0.5) / s));
          const Eigen::Vector3d origin = target_from_cam.translation;
          const Eigen::Vector3d dir = target_from_cam.rotation * ray;
          double value = background;
          if (ray.z() > 0 && dir.z() != 0 && -origin.z() / dir.z() > 0) {
            const Eigen::Vector3d p = origin - origin.z() / dir.z() * dir;
            const int ia = static_cast<int>(std::floor(p.x() / sq)) + 1, ib = static_cast<int>(std::floor(p.y() / sq)) + 1;
            if (ia >= 0 && ia <= target.board.CornerCols() && ib >= 0 && ib <= target.board.CornerRows()) {
              value = (ia + ib) % 2 == 0 ? 0 : 255;
            } else if (p.x() >= -2 * sq && p.x() < (target.board.CornerCols() + 1) * sq && p.y() >= -2 * sq &&
                       p.y() < (target.board.CornerRows() + 1) * sq) {
              value = 255;
            }
          }
          sum += value;
        }
      }
      grey.push_back(sum / (s * s));
    }
  }
  return grey;
}

struct CornerStats {
  std::vector<double> errors;
  void Add(const std::vector<cv::Point2f>& detected, const CornerView& truth) {
    for (const cv::Point2f& d : detected) {
      // OpenCV's first pixel centre is (0, 0), ours (0.5, 0.5).
      const Eigen::Vector2d ours(d.x + 0.5, d.y + 0.5);
      double best = 1e9;
      for (const CornerObservation& t : truth.corners) best = std::min(best, (t.xy - ours).norm());
      errors.push_back(best);
    }
  }
  double Max() const { return *std::max_element(errors.begin(), errors.end()); }
  double Mean() const { return std::accumulate(errors.begin(), errors.end(), 0.0) / errors.size(); }
  double FractionBelow(double limit) const {
    return std::count_if(errors.begin(), errors.end(), [&](double e) { return e < limit; }) / double(errors.size());
  }
};

// Renders the chessboard at random poses through the camera and checks (1)
// that the image equals an independent analytic rendering of the board, and
// (2) that OpenCV's sub-pixel corners (findChessboardCornersSB, and
// findChessboardCorners + cornerSubPix with a window of a third of the
// smallest projected square) land on the written truth after the pixel-origin
// conversion. OpenCV's detectors themselves err by a few hundredths of a pixel
// on strongly foreshortened or very large squares (measured on the analytic
// images too), so the bound is on 95% of the corners, with a looser maximum.
void CheckChessboardCorners(const CornerCase& c) {
  const int cols = 9, rows = 6;
  const Scene scene = MakeChessboardScene(cols, rows, 0.04);
  GlRenderer& gl = SharedGl();
  std::string error;
  ASSERT_TRUE(gl.Upload(scene, &error)) << error;
  const Camera camera = Camera::Create(1, c.model, 1280, 960, c.params);
  ViewRenderOptions options;
  options.supersample = 3;
  ViewRenderer renderer(&gl, camera, options);
  const auto poses = ChessboardTrajectory(scene, camera, 3, 11, &error);
  ASSERT_TRUE(poses) << error;
  CornerStats sb_stats, subpix_stats;
  double image_diff_sum = 0;
  size_t image_diff_count = 0;
  for (const Rigid3d& cam_from_world : *poses) {
    double near_z, far_z;
    ClipPlanes(scene.Bounds(), cam_from_world, &near_z, &far_z);
    RgbImage image;
    DepthMap depth;
    ASSERT_TRUE(renderer.Render(cam_from_world, near_z, far_z, &image, &depth, &error)) << error;
    const CornerView truth = ProjectCorners(*scene.target, camera, cam_from_world);
    ASSERT_EQ(truth.corners.size(), static_cast<size_t>(cols * rows));
    cv::Mat rgb(image.height, image.width, CV_8UC3, image.rgb.data()), grey;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);

    const int row_step = 12;
    const std::vector<double> analytic = AnalyticChessboardRows(scene, camera, cam_from_world, 3, row_step);
    size_t k = 0;
    for (int row = 0; row < grey.rows; row += row_step) {
      for (int col = 0; col < grey.cols; ++col, ++k) {
        image_diff_sum += std::abs(grey.at<uint8_t>(row, col) - analytic[k]);
        ++image_diff_count;
      }
    }

    std::vector<cv::Point2f> sb;
    ASSERT_TRUE(cv::findChessboardCornersSB(grey, cv::Size(cols, rows), sb, cv::CALIB_CB_ACCURACY));
    ASSERT_EQ(sb.size(), static_cast<size_t>(cols * rows));
    sb_stats.Add(sb, truth);
    double min_side = 1e9;
    for (int j = 0; j < rows; ++j) {
      for (int i = 0; i < cols; ++i) {
        const Eigen::Vector2d& p = truth.corners[j * cols + i].xy;
        if (i + 1 < cols) min_side = std::min(min_side, (truth.corners[j * cols + i + 1].xy - p).norm());
        if (j + 1 < rows) min_side = std::min(min_side, (truth.corners[(j + 1) * cols + i].xy - p).norm());
      }
    }
    const int window = std::clamp(static_cast<int>(min_side / 3), 2, 11);
    std::vector<cv::Point2f> classic;
    ASSERT_TRUE(cv::findChessboardCorners(grey, cv::Size(cols, rows), classic));
    cv::cornerSubPix(grey, classic, cv::Size(window, window), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    subpix_stats.Add(classic, truth);
  }
  const double image_diff = image_diff_sum / image_diff_count;
  std::printf("%s: image vs analytic rendering: mean |grey difference| %.3f\n", c.name, image_diff);
  std::printf("%s: findChessboardCornersSB: mean %.4f px, max %.4f px, %.1f%% < 0.1 px\n", c.name, sb_stats.Mean(),
              sb_stats.Max(), 100 * sb_stats.FractionBelow(0.1));
  std::printf("%s: cornerSubPix: mean %.4f px, max %.4f px, %.1f%% < 0.1 px\n", c.name, subpix_stats.Mean(),
              subpix_stats.Max(), 100 * subpix_stats.FractionBelow(0.1));
  EXPECT_LT(image_diff, c.model == CameraModelId::kPinhole ? 0.6 : 1.5) << c.name;
  EXPECT_LT(sb_stats.Mean(), 0.05) << c.name;
  EXPECT_GE(sb_stats.FractionBelow(0.1), 0.95) << c.name;
  EXPECT_LT(sb_stats.Max(), 0.25) << c.name;
  // cornerSubPix is the less accurate of the two on tilted boards (its window
  // sees the neighbouring edges): 0.13 px maximum on the analytic images.
  EXPECT_LT(subpix_stats.Mean(), 0.06) << c.name;
  EXPECT_GE(subpix_stats.FractionBelow(0.1), 0.9) << c.name;
  EXPECT_LT(subpix_stats.Max(), 0.35) << c.name;
}

TEST(ChessboardTruth, OpenCvCornersMatchPinholeTruth) {
  CheckChessboardCorners({"PINHOLE", CameraModelId::kPinhole, {1000, 1000, 640, 480}});
}

TEST(ChessboardTruth, OpenCvCornersMatchDistortedOpenCvTruth) {
  CheckChessboardCorners({"OPENCV", CameraModelId::kOpenCV, {900, 905, 650, 470, -0.25, 0.08, 0.001, -0.0015}});
}

TEST(ChessboardTruth, OpenCvCornersMatchFisheyeTruth) {
  CheckChessboardCorners({"OPENCV_FISHEYE", CameraModelId::kOpenCVFisheye, {700, 700, 640, 480, 0.05, 0.01, -0.005, 0.001}});
}

// Distorted renders carry the model's distortion: the image of the OPENCV
// camera equals the PINHOLE image warped by ImgFromCam, checked through the
// chessboard corners above, and here densely: every pixel of the distorted
// view sampled from the undistorted render at CamFromImg.
TEST(DistortedRender, MatchesUndistortedRenderWarpedThroughModel) {
  const Scene scene = MakeCourtyardScene(3, {24, 6, 1024, 40000});
  GlRenderer& gl = SharedGl();
  std::string error;
  ASSERT_TRUE(gl.Upload(scene, &error)) << error;
  const Camera pinhole = Camera::Create(1, CameraModelId::kPinhole, 320, 240, {160, 160, 160, 120});
  const Camera distorted = Camera::Create(2, CameraModelId::kOpenCV, 320, 240, {200, 200, 162, 118, -0.2, 0.04, 0.001, 0.0005});
  ViewRenderOptions options;
  options.supersample = 1;
  ViewRenderer pinhole_renderer(&gl, pinhole, options);
  ViewRenderer distorted_renderer(&gl, distorted, options);
  const Rigid3d cam_from_world = OrbitTrajectory(scene, 8, 15, 0)[1];
  double near_z, far_z;
  ClipPlanes(scene.Bounds(), cam_from_world, &near_z, &far_z);
  RgbImage a, b;
  DepthMap da, db;
  ASSERT_TRUE(pinhole_renderer.Render(cam_from_world, near_z, far_z, &a, &da, &error)) << error;
  ASSERT_TRUE(distorted_renderer.Render(cam_from_world, near_z, far_z, &b, &db, &error)) << error;
  // Depth: the distorted view's depth at a pixel equals the pinhole view's at
  // the pinhole projection of the same ray.
  int compared = 0, depth_agree = 0;
  std::vector<double> colour_diffs;
  for (int row = 4; row < 236; row += 3) {
    for (int col = 4; col < 316; col += 3) {
      const Eigen::Vector2d xy(col + 0.5, row + 0.5);
      const Eigen::Vector3d ray = distorted.CamFromImg(xy);
      const Eigen::Vector2d in_pinhole = *pinhole.ImgFromCam(ray);
      if (in_pinhole.x() < 1 || in_pinhole.y() < 1 || in_pinhole.x() > 319 || in_pinhole.y() > 239) continue;
      const std::optional<double> zb = InterpolateDepth(db, xy, 0.05);
      const std::optional<double> za = InterpolateDepth(da, in_pinhole, 0.05);
      if (!za || !zb) continue;
      ++compared;
      if (std::abs(*za - *zb) < 1e-5 * *za) ++depth_agree;
      const int pc = static_cast<int>(in_pinhole.x()), pr = static_cast<int>(in_pinhole.y());
      colour_diffs.push_back(std::abs(int(a.rgb[(pr * 320 + pc) * 3 + 1]) - int(b.rgb[(row * 320 + col) * 3 + 1])));
    }
  }
  ASSERT_GT(compared, 3000);
  EXPECT_GT(depth_agree, 0.99 * compared);
  std::sort(colour_diffs.begin(), colour_diffs.end());
  // Textures are high-contrast: a one-pixel misplacement would give large
  // differences; nearest-pixel lookup against bilinear resampling gives small ones.
  EXPECT_LT(colour_diffs[colour_diffs.size() / 2], 12) << "median green difference";
}

TEST(BuiltinScene, CourtyardHasAbout100kTrianglesAndThousandsOfSiftFeatures) {
  const Scene scene = MakeCourtyardScene(0);
  EXPECT_GT(scene.NumTriangles(), 90000u);
  EXPECT_LT(scene.NumTriangles(), 130000u);
  EXPECT_EQ(scene.Validate(), "");
  GlRenderer& gl = SharedGl();
  std::string error;
  ASSERT_TRUE(gl.Upload(scene, &error)) << error;
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 640, 480, {576, 576, 320, 240});
  ViewRenderOptions options;
  options.supersample = 2;
  ViewRenderer renderer(&gl, camera, options);
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  for (const auto& poses : {OrbitTrajectory(scene, 4, 20, 0), ForwardTrajectory(scene, 3)}) {
    for (const Rigid3d& cam_from_world : poses) {
      double near_z, far_z;
      ClipPlanes(scene.Bounds(), cam_from_world, &near_z, &far_z);
      RgbImage image;
      DepthMap depth;
      ASSERT_TRUE(renderer.Render(cam_from_world, near_z, far_z, &image, &depth, &error)) << error;
      cv::Mat rgb(image.height, image.width, CV_8UC3, image.rgb.data()), grey;
      cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
      std::vector<cv::KeyPoint> keypoints;
      sift->detect(grey, keypoints);
      std::printf("SIFT keypoints in a 640x480 view: %zu\n", keypoints.size());
      EXPECT_GT(keypoints.size(), 2000u);
    }
  }
}

TEST(BuiltinScene, SameSeedSameSceneOtherSeedOtherTextures) {
  const CourtyardOptions small{24, 6, 256, 20000};
  const Scene a = MakeCourtyardScene(5, small), b = MakeCourtyardScene(5, small), c = MakeCourtyardScene(6, small);
  ASSERT_EQ(a.textures.size(), b.textures.size());
  for (size_t t = 0; t < a.textures.size(); ++t) EXPECT_EQ(a.textures[t].rgba, b.textures[t].rgba);
  EXPECT_NE(a.textures[0].rgba, c.textures[0].rgba);
}

}  // namespace
}  // namespace mvg::synth
