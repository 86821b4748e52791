// Two-view accuracy against the best possible answer: on mvg-render's
// courtyard (10 orbit views, 1024x768, 1500 ground-truth points drawn per
// view, about 1000-1700 true matches a pair, with 0.5 px noise and 30%
// outlier matches) every verified pair's relative pose must come
// within kMaxGapDeg of the maximum-likelihood pose from the true matches
// alone (least-squares Sampson refinement on exactly those matches, started
// at the true pose): the noise floor of that pair, not a round number.
// CALIBRATED and PLANAR pairs alike (the floor and walls make most pairs
// PLANAR, as COLMAP classifies them). Measured on this scene: worst gap 0.0132
// deg over 45 pairs (24 CALIBRATED, 21 PLANAR); 0.0333 deg before PLANAR pairs
// were refined and the final least-squares step existed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <vector>

#include "lib/estimators/two_view_geometry.h"
#include "lib/geometry/rotation.h"
#include "lib/io/colmap_model.h"
#include "lib/optim/refine.h"
#include "tests/small_run.h"
#include "tests/test_util.h"
#include "tests/twoview/synthetic_scene.h"

namespace mvg {
namespace {

constexpr double kMaxGapDeg = 0.02;

double AngleBetweenDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return RadToDeg(std::atan2(a.cross(b).norm(), a.dot(b)));
}

double RotationGapDeg(const Rigid3d& a, const Rigid3d& b) {
  return RadToDeg(a.rotation.angularDistance(b.rotation));
}

// The ML relative pose from the pair's true matches: least squares on the
// Sampson error (first-order ML under Gaussian pixel noise) from the truth.
Rigid3d GoldStandardPose(const Camera& camera1, const Camera& camera2, const std::vector<Eigen::Vector2d>& xy1,
                         const std::vector<Eigen::Vector2d>& xy2, const Rigid3d& true_cam2_from_cam1) {
  std::vector<Eigen::Vector2d> n1, n2;
  for (size_t i = 0; i < xy1.size(); ++i) {
    const Eigen::Vector3d r1 = camera1.CamFromImg(xy1[i]), r2 = camera2.CamFromImg(xy2[i]);
    if (r1.z() <= 0 || r2.z() <= 0) continue;
    n1.push_back(r1.hnormalized());
    n2.push_back(r2.hnormalized());
  }
  RefineOptions options;
  options.loss = LossFunctionType::kTrivial;
  options.max_num_iterations = 200;
  Rigid3d pose = true_cam2_from_cam1;
  pose.translation.normalize();
  EXPECT_TRUE(RefineRelativePose(options, n1, n2, &pose));
  return pose;
}

TEST(TwoViewAccuracy, EveryPairWithinNoiseFloorOfGoldStandardOnRenderedCourtyard) {
  const std::string d = test::MakeTempDir();
  const auto r = test::RunCommand(test::ToolPath("render") +
                                  " -q --views 10 --image-size 1024x768 --camera-model SIMPLE_RADIAL --camera-params 800,512,384,-0.03 "
                                  "--points-per-view 1500 --supersample 1 --seed 1 --out " + d + "/render");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Reconstruction rendered;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(d + "/render/gt", &rendered, &error)) << error;
  synthetic::SceneOptions scene_options;
  scene_options.seed = 1;
  const synthetic::Scene scene = synthetic::SceneFromTruth(rendered, scene_options);
  ASSERT_GE(scene.features.pairs.size(), 30u);
  // Under MVG_TEST_SMALL every third pair (15 of 45) is checked, each with
  // the same bar: the gold standard's bundle adjustment and the estimation
  // of all 45 pairs take minutes under ASan.
  const size_t pair_stride = test::SmallOr(1, 3);

  TwoViewGeometryOptions options;
  std::map<TwoViewConfig, int> configs;
  double worst_rotation_gap = 0, worst_translation_gap = 0;
  size_t num_verified = 0;
  for (size_t p = 0; p < scene.features.pairs.size(); p += pair_stride) {
    const ImagePairMatches& pair = scene.features.pairs[p];
    const Image& image1 = scene.truth.images.at(pair.image_id1);
    const Image& image2 = scene.truth.images.at(pair.image_id2);
    const Camera& camera1 = scene.truth.cameras.at(image1.camera_id);
    const Camera& camera2 = scene.truth.cameras.at(image2.camera_id);
    std::vector<Eigen::Vector2d> keypoints1, keypoints2, true1, true2;
    for (const Point2D& p : image1.points2D) keypoints1.push_back(p.xy);
    for (const Point2D& p : image2.points2D) keypoints2.push_back(p.xy);
    for (const FeatureMatch& m : pair.matches) {
      const point3D_t id1 = image1.points2D[m.point2D_idx1].point3D_id;
      if (id1 != kInvalidPoint3DId && id1 == image2.points2D[m.point2D_idx2].point3D_id) {
        true1.push_back(keypoints1[m.point2D_idx1]);
        true2.push_back(keypoints2[m.point2D_idx2]);
      }
    }
    const Rigid3d truth = image2.cam_from_world * image1.cam_from_world.Inverse();
    const Rigid3d gold = GoldStandardPose(camera1, camera2, true1, true2, truth);

    options.ransac.random_seed = (uint64_t(pair.image_id1) << 32) | pair.image_id2;
    const TwoViewGeometry geometry =
        EstimateTwoViewGeometry(options, &camera1, keypoints1, &camera2, keypoints2, pair.matches);
    ++configs[geometry.config];
    ASSERT_TRUE(geometry.config == TwoViewConfig::kCalibrated || geometry.config == TwoViewConfig::kPlanar)
        << "pair (" << pair.image_id1 << ", " << pair.image_id2 << "): " << TwoViewConfigName(geometry.config);
    ++num_verified;
    const double rotation_gap = RotationGapDeg(geometry.cam2_from_cam1, gold);
    const double translation_gap = AngleBetweenDeg(geometry.cam2_from_cam1.translation, gold.translation);
    const double gold_error = RotationGapDeg(gold, truth);
    worst_rotation_gap = std::max(worst_rotation_gap, rotation_gap);
    worst_translation_gap = std::max(worst_translation_gap, translation_gap);
    EXPECT_LE(rotation_gap, kMaxGapDeg)
        << "pair (" << pair.image_id1 << ", " << pair.image_id2 << ") " << TwoViewConfigName(geometry.config)
        << ": rotation " << rotation_gap << " deg from the gold standard (gold is " << gold_error
        << " deg from the truth, ours " << RotationGapDeg(geometry.cam2_from_cam1, truth) << "), "
        << true1.size() << " true matches";
    if (rotation_gap > kMaxGapDeg || translation_gap > 0.5) {
      std::printf("pair (%u, %u) %s: rotation gap %.4f deg, translation gap %.4f deg, gold %.4f deg from truth\n",
                  pair.image_id1, pair.image_id2, TwoViewConfigName(geometry.config), rotation_gap,
                  translation_gap, gold_error);
    }
  }
  std::printf("%zu pairs (%d CALIBRATED, %d PLANAR): worst rotation gap %.4f deg, worst translation-direction "
              "gap %.4f deg\n",
              num_verified, configs[TwoViewConfig::kCalibrated], configs[TwoViewConfig::kPlanar],
              worst_rotation_gap, worst_translation_gap);
}

}  // namespace
}  // namespace mvg
