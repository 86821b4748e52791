#include "lib/camera/camera.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include "tests/test_util.h"

namespace mvg {
namespace {

// Realistic cameras of every model, 1280x960, with strong distortion so that
// undistortion is exercised up to the image corners.
std::vector<Camera> TestCameras() {
  return {
      Camera::Create(1, CameraModelId::kSimplePinhole, 1280, 960, {900, 640.5, 479.5}),
      Camera::Create(2, CameraModelId::kPinhole, 1280, 960, {900, 910, 650, 470}),
      Camera::Create(3, CameraModelId::kSimpleRadial, 1280, 960, {900, 640, 480, -0.12}),
      Camera::Create(4, CameraModelId::kRadial, 1280, 960, {900, 640, 480, -0.2, 0.05}),
      Camera::Create(5, CameraModelId::kOpenCV, 1280, 960,
                     {800, 805, 641, 478, -0.28, 0.07, 0.001, -0.0005}),
      Camera::Create(6, CameraModelId::kOpenCVFisheye, 1280, 960,
                     {400, 401, 640, 480, 0.05, -0.01, 0.002, -0.0002}),
      Camera::Create(7, CameraModelId::kFullOpenCV, 1280, 960,
                     {800, 805, 641, 478, -0.25, 0.08, 0.001, -0.0005, -0.005, 0.05, 0.005, 0.0}),
  };
}

TEST(Camera, ModelIdsNamesAndParamCountsAreColmaps) {
  const std::vector<std::tuple<int, std::string, int>> expected = {
      {0, "SIMPLE_PINHOLE", 3}, {1, "PINHOLE", 4},        {2, "SIMPLE_RADIAL", 4},
      {3, "RADIAL", 5},         {4, "OPENCV", 8},         {5, "OPENCV_FISHEYE", 8},
      {6, "FULL_OPENCV", 12}};
  for (const auto& [id, name, num_params] : expected) {
    const auto model_id = CameraModelIdFromName(name);
    ASSERT_TRUE(model_id) << name;
    EXPECT_EQ(static_cast<int>(*model_id), id);
    EXPECT_EQ(CameraModelName(*CameraModelIdFromInt(id)), name);
    EXPECT_EQ(NumParamsOfModel(*model_id), num_params);
  }
  EXPECT_FALSE(CameraModelIdFromName("PINHOLE_WITH_TYPO"));
  EXPECT_FALSE(CameraModelIdFromInt(99));
}

// Pixel -> ray -> point at several depths -> pixel, over a grid covering the
// whole image including its corners and edges.
TEST(Camera, RoundTripOverWholeImageAndDepths) {
  for (const Camera& camera : TestCameras()) {
    double max_error_px = 0;
    for (int gy = 0; gy <= 24; ++gy) {
      for (int gx = 0; gx <= 32; ++gx) {
        const Eigen::Vector2d xy(camera.width * gx / 32.0, camera.height * gy / 24.0);
        const Eigen::Vector3d ray_in_cam = camera.CamFromImg(xy);
        ASSERT_TRUE(ray_in_cam.allFinite()) << camera.ModelName();
        for (double depth : {0.1, 1.0, 7.5, 1000.0}) {
          const auto back = camera.ImgFromCam(depth * ray_in_cam);
          ASSERT_TRUE(back) << camera.ModelName() << " at " << xy.transpose();
          max_error_px = std::max(max_error_px, (*back - xy).norm());
        }
      }
    }
    EXPECT_LT(max_error_px, 1e-8) << camera.ModelName();
  }
}

// Point -> pixel -> ray: the ray points at the point.
TEST(Camera, ProjectThenUnprojectGivesTheRay) {
  auto rng = test::TestRng();
  for (const Camera& camera : TestCameras()) {
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector2d on_plane = test::UniformVector2(rng, {-0.6, -0.45}, {0.6, 0.45});
      const Eigen::Vector3d point_in_cam(on_plane.x(), on_plane.y(), 1.0);
      const Eigen::Vector3d scaled = point_in_cam * test::Uniform(rng, 0.5, 20);
      const auto xy = camera.ImgFromCam(scaled);
      ASSERT_TRUE(xy);
      const Eigen::Vector3d ray = camera.CamFromImg(*xy);
      EXPECT_LT(ray.normalized().cross(scaled.normalized()).norm(), 1e-10) << camera.ModelName();
    }
  }
}

TEST(Camera, PerspectiveModelsRejectPointsBehind) {
  for (const Camera& camera : TestCameras()) {
    if (camera.model_id == CameraModelId::kOpenCVFisheye) continue;
    EXPECT_FALSE(camera.ImgFromCam(Eigen::Vector3d(0.1, 0.2, -1.0))) << camera.ModelName();
    EXPECT_FALSE(camera.ImgFromCam(Eigen::Vector3d(0.1, 0.2, 0.0))) << camera.ModelName();
  }
}

TEST(Camera, FisheyeSeesBeyondNinetyDegrees) {
  const Camera camera = TestCameras()[5];
  const Eigen::Vector3d behind_in_cam(1.0, 0.3, -0.2);  // About 101 degrees off axis.
  const auto xy = camera.ImgFromCam(behind_in_cam);
  ASSERT_TRUE(xy);
  const Eigen::Vector3d ray = camera.CamFromImg(*xy);
  EXPECT_LE(ray.z(), 0);
  EXPECT_LT(ray.normalized().cross(behind_in_cam.normalized()).norm(), 1e-10);
  EXPECT_FALSE(camera.ImgFromCam(Eigen::Vector3d(0, 0, -1)));  // The pole.
}

// The parameter order and formulas agree with OpenCV's own projection.
TEST(Camera, MatchesOpenCVProjection) {
  auto rng = test::TestRng();
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d xy = test::UniformVector2(rng, {-0.7, -0.5}, {0.7, 0.5});
    points.emplace_back(xy.x(), xy.y(), 1.0);
  }
  const cv::Mat zero = cv::Mat::zeros(3, 1, CV_64F);
  for (const Camera& camera : TestCameras()) {
    const auto& p = camera.params;
    std::vector<cv::Point2d> projected;
    cv::Matx33d K(camera.FocalLengthX(), 0, camera.PrincipalPointX(), 0, camera.FocalLengthY(),
                  camera.PrincipalPointY(), 0, 0, 1);
    switch (camera.model_id) {
      case CameraModelId::kOpenCV:
        cv::projectPoints(points, zero, zero, K, std::vector<double>{p[4], p[5], p[6], p[7]}, projected);
        break;
      case CameraModelId::kFullOpenCV:
        cv::projectPoints(points, zero, zero, K,
                          std::vector<double>{p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11]}, projected);
        break;
      case CameraModelId::kOpenCVFisheye:
        cv::fisheye::projectPoints(points, projected, zero, zero, K,
                                   std::vector<double>{p[4], p[5], p[6], p[7]});
        break;
      case CameraModelId::kRadial:
        cv::projectPoints(points, zero, zero, K, std::vector<double>{p[3], p[4], 0, 0}, projected);
        break;
      case CameraModelId::kSimpleRadial:
        cv::projectPoints(points, zero, zero, K, std::vector<double>{p[3], 0, 0, 0}, projected);
        break;
      default:
        cv::projectPoints(points, zero, zero, K, std::vector<double>{}, projected);
    }
    for (size_t i = 0; i < points.size(); ++i) {
      const auto xy = camera.ImgFromCam(Eigen::Vector3d(points[i].x, points[i].y, points[i].z));
      ASSERT_TRUE(xy);
      // OpenCV's pixel centres are at integers; our K and OpenCV's K are the
      // same numbers, so the values agree directly.
      EXPECT_NEAR(xy->x(), projected[i].x, 1e-9) << camera.ModelName();
      EXPECT_NEAR(xy->y(), projected[i].y, 1e-9) << camera.ModelName();
    }
  }
}

// The templated models run on ceres::Jet and their derivatives match finite
// differences.
TEST(Camera, ImgFromCamDifferentiatesWithJets) {
  using Jet = ceres::Jet<double, 3>;
  const Camera camera = TestCameras()[4];  // OPENCV
  const Eigen::Vector3d point(0.3, -0.2, 2.0);
  Jet params[8];
  for (int i = 0; i < 8; ++i) params[i] = Jet(camera.params[i]);
  Jet x, y;
  ASSERT_TRUE(OpenCVModel::ImgFromCam(params, Jet(point.x(), 0), Jet(point.y(), 1), Jet(point.z(), 2), &x, &y));
  for (int k = 0; k < 3; ++k) {
    const double h = 1e-6;
    Eigen::Vector3d plus = point, minus = point;
    plus(k) += h;
    minus(k) -= h;
    const Eigen::Vector2d numeric = (*camera.ImgFromCam(plus) - *camera.ImgFromCam(minus)) / (2 * h);
    EXPECT_NEAR(x.v[k], numeric.x(), 1e-5);
    EXPECT_NEAR(y.v[k], numeric.y(), 1e-5);
  }
  // CamFromImg, iterative, runs on Jets too.
  Jet u, v, w;
  ASSERT_TRUE(OpenCVModel::CamFromImg(params, Jet(700.0), Jet(300.0), &u, &v, &w));
  EXPECT_TRUE(std::isfinite(u.a) && std::isfinite(v.a));
}

TEST(Camera, ValidateNamesTheProblem) {
  Camera camera = Camera::Create(1, CameraModelId::kPinhole, 640, 480, {500, 500, 320, 240});
  EXPECT_EQ(camera.Validate(), "");
  Camera wrong_count = camera;
  wrong_count.params.pop_back();
  EXPECT_NE(wrong_count.Validate().find("takes 4 params"), std::string::npos);
  Camera not_finite = camera;
  not_finite.params[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(not_finite.Validate().find("not finite"), std::string::npos);
  Camera empty = camera;
  empty.width = 0;
  EXPECT_NE(empty.Validate().find("empty"), std::string::npos);
  Camera negative_focal = camera;
  negative_focal.params[0] = -1;
  EXPECT_NE(negative_focal.Validate().find("focal"), std::string::npos);
  Camera unknown = camera;
  unknown.model_id = static_cast<CameraModelId>(42);
  EXPECT_NE(unknown.Validate().find("unknown"), std::string::npos);
  EXPECT_THROW(Camera::Create(1, CameraModelId::kOpenCV, 1, 1, {1, 2}), std::invalid_argument);
}

TEST(Camera, CreateDefaultCentresPrincipalPoint) {
  const Camera camera = Camera::CreateDefault(3, CameraModelId::kOpenCV, 1000, 1920, 1080);
  EXPECT_EQ(camera.params.size(), 8u);
  EXPECT_EQ(camera.FocalLengthX(), 1000);
  EXPECT_EQ(camera.FocalLengthY(), 1000);
  EXPECT_EQ(camera.PrincipalPointX(), 960);
  EXPECT_EQ(camera.PrincipalPointY(), 540);
  EXPECT_FALSE(camera.HasDistortion());
  const Eigen::Matrix3d K = camera.CalibrationMatrix();
  EXPECT_EQ(K(0, 2), 960);
}

}  // namespace
}  // namespace mvg
