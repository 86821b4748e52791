#include "lib/eval/keypoint_accuracy.h"

#include <gtest/gtest.h>

#include <random>

namespace mvg {
namespace {

constexpr double kTolerance = 1e-9;

ImageKeypoints Grid(double shift_x, double shift_y, double scale) {
  ImageKeypoints keypoints;
  keypoints.has_shape = true;
  for (int y = 0; y < 10; ++y) {
    for (int x = 0; x < 10; ++x) {
      keypoints.keypoints.push_back({Eigen::Vector2d(10 * x + shift_x, 10 * y + shift_y), scale, 0});
    }
  }
  return keypoints;
}

// A constant shift is found exactly; keypoints too far or of another scale
// are not paired; two orientations at one location pair once.
TEST(KeypointAccuracy, PairsAndSummarizesOffsets) {
  ImageKeypoints a = Grid(0, 0, 2.0);
  a.keypoints.push_back(a.keypoints[5]);  // A second orientation.
  a.keypoints.back().orientation = 1.0;
  const ImageKeypoints b = Grid(0.3, -0.2, 2.1);
  const OffsetSummary summary = SummarizeOffsets(PairKeypoints(a, b, 2.0, 1.1));
  EXPECT_EQ(summary.count, 100u);
  EXPECT_NEAR(summary.mean_dx, 0.3, kTolerance);
  EXPECT_NEAR(summary.mean_dy, -0.2, kTolerance);
  EXPECT_NEAR(summary.median_dx, 0.3, kTolerance);
  EXPECT_NEAR(summary.std_dx, 0, kTolerance);
  EXPECT_TRUE(PairKeypoints(a, Grid(0, 0, 4.0), 2.0, 1.1).empty());   // Another scale.
  EXPECT_TRUE(PairKeypoints(a, Grid(2.5, 0, 2.0), 2.0, 1.1).empty());  // Too far.
  EXPECT_EQ(ScaleOctave(1.0), -1);
  EXPECT_EQ(ScaleOctave(2.0), 0);
  EXPECT_EQ(ScaleOctave(7.0), 2);
}

// Keypoints at the exact projections of the reference's points reproject with
// zero error and have zero Sampson error; shifted ones do not.
TEST(KeypointAccuracy, ReferenceTracksAndSampson) {
  Reconstruction reference;
  Camera camera = Camera::CreateDefault(1, CameraModelId::kSimpleRadial, 500, 640, 480);
  camera.params[3] = -0.05;
  reference.cameras[1] = camera;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uniform(-1, 1);
  FeatureMatches features;
  for (image_t id = 1; id <= 3; ++id) {
    Image image;
    image.image_id = id;
    image.name = "view" + std::to_string(id) + ".png";
    image.camera_id = 1;
    image.cam_from_world = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * id, Eigen::Vector3d::UnitY())),
                                   Eigen::Vector3d(0.3 * id, 0.05 * id, 0));
    reference.images[id] = image;
    features.images[id].image_id = id;
    features.images[id].name = image.name;
  }
  for (int p = 0; p < 50; ++p) {
    const double z = 5 + uniform(rng), y = uniform(rng), x = uniform(rng);  // gcc's order (tests/test_util.h)
    const Eigen::Vector3d xyz(x, y, z);
    std::vector<TrackElement> track;
    for (auto& [id, image] : reference.images) {
      const Eigen::Vector2d xy = *camera.ImgFromCam(image.cam_from_world * xyz);
      image.points2D.push_back({xy, kInvalidPoint3DId});
      features.images[id].keypoints.push_back({xy, 1.0, 0});
      track.push_back({id, static_cast<point2D_t>(image.points2D.size() - 1)});
    }
    reference.AddPoint3D(xyz, track);
  }
  std::map<std::string, const ImageKeypoints*> by_name;
  for (const auto& [id, k] : features.images) by_name[k.name] = &k;
  ReprojectionSummary exact = ReprojectReferenceTracks(reference, by_name, 2.0);
  EXPECT_EQ(exact.tracks, 50u);
  EXPECT_EQ(exact.observations, 150u);
  EXPECT_LT(exact.rms_px, 1e-6);
  TwoViewGeometry geometry;
  geometry.image_id1 = 1;
  geometry.image_id2 = 3;
  for (uint32_t i = 0; i < 50; ++i) geometry.inlier_matches.push_back({i, i});
  for (double e : ReferenceSampsonErrorsPx(reference, features, {geometry})) EXPECT_LT(e, 1e-6);
  // One view's keypoints 0.5 px off in y: both measures see it.
  for (Keypoint& k : features.images[3].keypoints) k.xy.y() += 0.5;
  EXPECT_GT(ReprojectReferenceTracks(reference, by_name, 2.0).rms_px, 0.1);
  const std::vector<double> shifted = ReferenceSampsonErrorsPx(reference, features, {geometry});
  ASSERT_EQ(shifted.size(), 50u);
  EXPECT_GT(Median(shifted), 0.05);
}

}  // namespace
}  // namespace mvg
