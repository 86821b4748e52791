// Degenerate geometry through the tools (#16): points on a plane or on a
// line, cameras sharing one centre (pure rotation, and the same view
// repeated), a single view. mvg-essential, mvg-pnp, mvg-triangulate and
// mvg-sfm must either refuse (exit 1, an "error:" line, no output written)
// or succeed honestly: every relative pose, absolute pose, point and model
// they report is close to the truth. No run may exit by a signal, and none
// may claim what the data cannot determine (a translation between cameras
// at one centre, points triangulated without a baseline, a pose about a
// line of points).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <filesystem>
#include <string>
#include <vector>

#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "tests/test_util.h"
#include "tests/twoview/synthetic_scene.h"

namespace mvg {
namespace {

using test::RunCommand;
using test::ToolPath;

// Largest rotation error (degrees) of a reported pose, relative pose or
// model; points farther than this fraction of the extent are wrong.
constexpr double kMaxRotationErrorDeg = 2.0;
constexpr double kMaxPointError = 0.02;

struct Layout {
  std::string name;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> centers_in_world;
  std::vector<Eigen::Vector3d> targets_in_world;  // where each camera looks
};

// A camera at `center` looking at `target` (y roughly down).
Rigid3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - center).normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam_rotation;
  world_from_cam_rotation << x, y, z;
  return Rigid3d(Eigen::Quaterniond(world_from_cam_rotation.transpose()),
                 -(world_from_cam_rotation.transpose() * center));
}

Layout MakeLayout(const std::string& name, std::mt19937_64& rng) {
  Layout layout;
  layout.name = name;
  const Eigen::Vector3d middle(0, 0, 10);
  for (int i = 0; i < 400; ++i) {
    const double u = test::Uniform(rng, -1, 1), v = test::Uniform(rng, -1, 1), w = test::Uniform(rng, -1, 1);
    if (name == "plane") layout.points.emplace_back(4 * u, 3 * v, 10 + 0.5 * u);
    if (name == "line") layout.points.emplace_back(4 * u, u, 10 + u);
    if (name != "plane" && name != "line") layout.points.emplace_back(5 * u, 3 * v, 10 + 3 * w);
  }
  const int num_views = name == "one-view" ? 1 : 5;
  for (int k = 0; k < num_views; ++k) {
    const double s = num_views == 1 ? 0 : -1 + 2.0 * k / (num_views - 1);
    if (name == "rotation") {  // one centre, five directions
      layout.centers_in_world.emplace_back(0, 0, 0);
      layout.targets_in_world.push_back(middle + Eigen::Vector3d(2 * s, 0.5 * s, 0));
    } else if (name == "same-view") {  // one centre, one direction
      layout.centers_in_world.emplace_back(0, 0, 0);
      layout.targets_in_world.push_back(middle);
    } else {
      layout.centers_in_world.emplace_back(3 * s, 0.5 * s, 0);
      layout.targets_in_world.push_back(middle);
    }
  }
  return layout;
}

// The truth as mvg-render would give it (cameras, poses, points and their
// exact projections), turned by the two-view rig into noisy keypoints,
// matches with outliers, 2D-3D correspondences and a poses-only model.
synthetic::Scene WriteLayout(const Layout& layout, const std::string& dir) {
  Reconstruction truth;
  truth.cameras[1] = Camera::Create(1, CameraModelId::kPinhole, 640, 480, {500, 500, 320, 240});
  for (size_t k = 0; k < layout.centers_in_world.size(); ++k) {
    Image image;
    image.image_id = static_cast<image_t>(k + 1);
    image.camera_id = 1;
    image.name = "view_" + std::to_string(k) + ".png";
    image.cam_from_world = LookAt(layout.centers_in_world[k], layout.targets_in_world[k]);
    truth.images[image.image_id] = image;
  }
  for (const Eigen::Vector3d& point : layout.points) {
    std::vector<TrackElement> track;
    for (auto& [image_id, image] : truth.images) {
      const Eigen::Vector3d point_in_cam = image.cam_from_world * point;
      const auto xy = truth.cameras.at(1).ImgFromCam(point_in_cam);
      if (point_in_cam.z() <= 0 || !xy || xy->x() < 0 || xy->y() < 0 || xy->x() > 640 || xy->y() > 480) continue;
      Point2D point2D;
      point2D.xy = *xy;
      track.push_back({image_id, static_cast<point2D_t>(image.points2D.size())});
      image.points2D.push_back(point2D);
    }
    if (!track.empty()) truth.AddPoint3D(point, track, {128, 128, 128});
  }
  synthetic::SceneOptions options;
  options.seed = 7;
  options.noise_px = 0.5;
  options.outlier_ratio = 0.2;
  options.min_common_points = 20;
  synthetic::Scene scene = synthetic::SceneFromTruth(truth, options);
  std::string error;
  EXPECT_TRUE(synthetic::WriteScene(scene, dir, &error)) << error;
  return scene;
}

// Largest error (degrees) of the model's relative rotations over all its
// image pairs against the truth's: the model's frame is its own.
double MaxRelativeRotationErrorDeg(const Reconstruction& truth, const Reconstruction& model) {
  std::map<std::string, Eigen::Quaterniond> true_rotation;
  for (const auto& [id, image] : truth.images) true_rotation[image.name] = image.cam_from_world.rotation;
  double max_error_deg = 0;
  for (const auto& [id1, image1] : model.images) {
    for (const auto& [id2, image2] : model.images) {
      if (id2 <= id1) continue;
      const Eigen::Quaterniond cam2_from_cam1 = image2.cam_from_world.rotation * image1.cam_from_world.rotation.inverse();
      const Eigen::Quaterniond true_cam2_from_cam1 =
          true_rotation.at(image2.name) * true_rotation.at(image1.name).inverse();
      max_error_deg = std::max(max_error_deg, cam2_from_cam1.angularDistance(true_cam2_from_cam1) * 180 / M_PI);
    }
  }
  return max_error_deg;
}

// A refusal: exit 1, an "error:" line, no raw exception, nothing at `out`.
void ExpectCleanRefusal(const test::CommandResult& r, const std::string& out) {
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("error: "), std::string::npos) << r.err;
  for (const char* raw : {"std::", "Check failed", "terminate called", "Assertion"}) {
    EXPECT_EQ(r.err.find(raw), std::string::npos) << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(out)) << out << " written by a failed run";
}

class DegenerateGeometry : public ::testing::TestWithParam<std::string> {};

TEST_P(DegenerateGeometry, ToolsRefuseOrReportOnlyWhatTheDataDetermines) {
  std::mt19937_64 rng = test::TestRng();
  const Layout layout = MakeLayout(GetParam(), rng);
  const std::string dir = test::MakeTempDir();
  const synthetic::Scene scene = WriteLayout(layout, dir + "/scene");
  const std::string s = dir + "/scene";
  const bool one_centre = GetParam() == "rotation" || GetParam() == "same-view";
  std::string error;

  // mvg-essential: each relative pose it gives matches the truth, and
  // cameras at one centre get no CALIBRATED geometry (its translation
  // would be noise).
  {
    const std::string out = dir + "/geometries.txt";
    const auto r = RunCommand(ToolPath("essential") + " -q --threads 1 --matches " + s + "/matches.txt --cameras " +
                              s + "/cameras.txt --out " + out);
    SCOPED_TRACE("mvg-essential on " + GetParam() + ": " + r.err);
    if (r.exit_code == 0) {
      std::vector<TwoViewGeometry> geometries;
      ASSERT_TRUE(ReadTwoViewGeometries(out, &geometries, &error)) << error;
      size_t num_without_pose = 0;
      const synthetic::ErrorStats stats = synthetic::EvaluateGeometries(scene.truth, geometries, &num_without_pose);
      if (stats.count > 0) EXPECT_LT(stats.max, kMaxRotationErrorDeg);
      for (const TwoViewGeometry& g : geometries) {
        if (one_centre) EXPECT_NE(g.config, TwoViewConfig::kCalibrated) << g.image_id1 << "-" << g.image_id2;
      }
      std::printf("%s: mvg-essential: %zu geometries, %zu with a pose (max rotation error %.3f deg)\n",
                  GetParam().c_str(), geometries.size(), stats.count, stats.max);
    } else {
      ExpectCleanRefusal(r, out);
      std::printf("%s: mvg-essential refused: %s", GetParam().c_str(), r.err.c_str());
    }
  }
  // mvg-pnp: each pose it reports ok matches the truth.
  {
    const std::string out = dir + "/poses.txt";
    const auto r = RunCommand(ToolPath("pnp") + " -q --threads 1 --correspondences " + s +
                              "/correspondences.txt --cameras " + s + "/cameras.txt --out " + out);
    SCOPED_TRACE("mvg-pnp on " + GetParam() + ": " + r.err);
    if (r.exit_code == 0) {
      std::vector<ImagePose> poses;
      ASSERT_TRUE(ReadPoses(out, &poses, &error)) << error;
      size_t num_failed = 0;
      const synthetic::ErrorStats stats = synthetic::EvaluatePoses(scene.truth, poses, &num_failed);
      if (stats.count > 0) EXPECT_LT(stats.max, kMaxRotationErrorDeg);
      std::printf("%s: mvg-pnp: %zu poses ok (max rotation error %.3f deg), %zu without a solution\n",
                  GetParam().c_str(), stats.count, stats.max, num_failed);
    } else {
      ExpectCleanRefusal(r, out);
      std::printf("%s: mvg-pnp refused: %s", GetParam().c_str(), r.err.c_str());
    }
  }
  // mvg-triangulate from the true poses: each point it gives is where the
  // truth has it; cameras at one centre determine no point at all.
  {
    const std::string out = dir + "/triangulated";
    const auto r = RunCommand(ToolPath("triangulate") + " -q --threads 1 --model " + s + "/poses_only --matches " +
                              s + "/matches.txt --out " + out);
    SCOPED_TRACE("mvg-triangulate on " + GetParam() + ": " + r.err);
    if (r.exit_code == 0) {
      Reconstruction model;
      ASSERT_TRUE(ReadColmapModel(out, &model, &error)) << error;
      if (one_centre) EXPECT_EQ(model.points3D.size(), 0u);
      size_t num_wrong = 0;
      const synthetic::ErrorStats stats = synthetic::EvaluatePoints(scene.truth, scene.extent, model, &num_wrong);
      if (stats.count > 0) EXPECT_LT(stats.median, kMaxPointError);
      EXPECT_LE(num_wrong, model.points3D.size() / 20);
      std::printf("%s: mvg-triangulate: %zu points (median error %.4f of the extent, %zu wrong)\n",
                  GetParam().c_str(), model.points3D.size(), stats.median, num_wrong);
    } else {
      ExpectCleanRefusal(r, out);
      std::printf("%s: mvg-triangulate refused: %s", GetParam().c_str(), r.err.c_str());
    }
  }
  // mvg-sfm: a model only where the views determine one, and then right.
  {
    const std::string out = dir + "/sparse";
    const auto r = RunCommand(ToolPath("sfm") + " -q --threads 1 --matches " + s + "/matches.txt --cameras " + s +
                              "/cameras.txt --out " + out);
    SCOPED_TRACE("mvg-sfm on " + GetParam() + ": " + r.err);
    if (r.exit_code == 0) {
      EXPECT_FALSE(one_centre || GetParam() == "line" || GetParam() == "one-view") << "a model from " << GetParam();
      Reconstruction model;
      ASSERT_TRUE(ReadColmapModel(out + "/0", &model, &error)) << error;
      const double max_error_deg = MaxRelativeRotationErrorDeg(scene.truth, model);
      EXPECT_LT(max_error_deg, kMaxRotationErrorDeg);
      std::printf("%s: mvg-sfm: %zu images registered (max relative rotation error %.3f deg)\n", GetParam().c_str(),
                  model.images.size(), max_error_deg);
    } else {
      ExpectCleanRefusal(r, out);
      std::printf("%s: mvg-sfm refused: %s", GetParam().c_str(), r.err.c_str());
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Layouts, DegenerateGeometry,
                         ::testing::Values("plane", "line", "rotation", "same-view", "one-view"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           std::string name = info.param;
                           name.erase(std::remove(name.begin(), name.end(), '-'), name.end());
                           return name;
                         });

}  // namespace
}  // namespace mvg
