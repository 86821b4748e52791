// The incremental mapper on rendered scenes (mvg-render's truth with noisy
// keypoints and outlier matches): every view registered in one model, pose
// accuracy after a similarity alignment, several models for disconnected
// scenes, determinism across thread counts, and the failure cases.
#include "lib/sfm/incremental_mapper.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "lib/scene/correspondence_graph.h"
#include "tests/sfm/sfm_scenes.h"
#include "tests/small_run.h"

namespace mvg {
namespace {

using test::CompareWithTruth;
using test::CachedNoisyVerifiedMatches;
using test::RenderedTruth;

constexpr double kMaxMedianRotationErrorDeg = 0.05;
constexpr double kMaxMedianCenterErrorRelative = 0.001;
constexpr double kSigmaPx = 0.5;
constexpr double kOutlierRatio = 0.2;

// Under MVG_TEST_SMALL (the sanitizer suite, #16) every rendered orbit has
// half its views, through the same mapper and against the same bars: at full
// size these tests were 30 of the ASan suite's 45 minutes.
std::string Views(int normal) { return "--views " + std::to_string(test::SmallOr(normal, normal / 2)); }
std::string Orbit30() { return Views(30) + " --image-size 640x480 --seed 5 --points-per-view 300"; }
std::string Duck() {
  return "--scene " + test::DataPath("gltf/Duck/Duck.glb") + " --trajectory orbit " + Views(24) +
         " --image-size 640x480 --seed 7 --points-per-view 300";
}

MapperInput KnownCameras(const Reconstruction& truth, const test::SceneMatches& scene) {
  MapperInput input;
  input.features = &scene.features;
  input.geometries = &scene.geometries;
  input.cameras = truth.cameras;
  for (const auto& [id, camera] : truth.cameras) {
    input.cameras_with_prior_focal_length.insert(id);
    input.fixed_cameras.insert(id);
  }
  return input;
}

void ExpectAccurate(const MapperResult& result, const Reconstruction& truth, const std::string& what) {
  ASSERT_EQ(result.models.size(), 1u) << what;
  EXPECT_EQ(result.models[0].images.size(), truth.images.size()) << what;
  const ModelComparison c = CompareWithTruth(result.models[0], truth);
  EXPECT_EQ(c.num_common_images, truth.images.size()) << what;
  EXPECT_LT(c.median_rotation_error_deg, kMaxMedianRotationErrorDeg) << what;
  EXPECT_LT(c.median_center_error_relative, kMaxMedianCenterErrorRelative) << what;
  std::printf("%s: %zu/%zu registered, median rotation %.4f deg, median centre %.5f of extent, AUC@1 %.4f\n",
              what.c_str(), c.num_common_images, truth.images.size(), c.median_rotation_error_deg,
              c.median_center_error_relative, c.auc.empty() ? 0.0 : c.auc[0]);
}

MapperResult Map(const MapperInput& input, int threads = 2, IncrementalMapperOptions options = {}) {
  options.num_threads = threads;
  MapperResult result;
  std::string error;
  EXPECT_TRUE(RunIncrementalMapper(options, input, &result, &error)) << error;
  return result;
}

TEST(IncrementalMapper, Builtin30ViewsKnownCamera) {
  const Reconstruction truth = RenderedTruth("orbit30", Orbit30());
  const auto scene = CachedNoisyVerifiedMatches("m1", truth, kSigmaPx, kOutlierRatio, true, 1);
  ExpectAccurate(Map(KnownCameras(truth, scene)), truth, "builtin_30");
}

// 100 views with 30 surface points drawn per view (about 3000 points, each
// seen by a third of the orbit): 28 CPU-s with the scene cached, 48 CPU-s
// with its rendering and verification (57 s / 102 s wall at load 13-14).
// The dense scene of 200 per view (23000 points, 970000 observations) is a
// measured script instead (scripts/sfm-scale; docs/sfm.md).
TEST(IncrementalMapper, Builtin100Views) {
  const Reconstruction truth = RenderedTruth("orbit100t", Views(100) + " --image-size 480x360 --seed 6 --points-per-view 30");
  // Sequential pairs (each view with its 4 neighbours on either side of the
  // closed orbit): exhaustive verification of 100 views would dominate the
  // test's time.
  const auto scene = CachedNoisyVerifiedMatches("m2t", truth, kSigmaPx, kOutlierRatio, true, 2, 0, 4);
  ExpectAccurate(Map(KnownCameras(truth, scene)), truth, "builtin_100");
}

TEST(IncrementalMapper, GltfDuck) {
  const Reconstruction truth = RenderedTruth("duck", Duck());
  const auto scene = CachedNoisyVerifiedMatches("m3", truth, kSigmaPx, kOutlierRatio, true, 3);
  ExpectAccurate(Map(KnownCameras(truth, scene)), truth, "gltf_duck");
}

// OPENCV with the focal length and distortion unknown (square pixels, as
// real cameras have): the mapper starts from 1.2 x the larger side and zero
// distortion, and refines the focal length, with fy following fx
// (IncrementalMapperOptions::refine_cameras), and the distortion in bundle
// adjustment. With fx and fy refined apart the mapper ended at fx 550, fy 953
// on such an orbit (docs/sfm.md).
// Kept at 30 views under MVG_TEST_SMALL: with the true focal length given,
// 15 views missed the bar (0.062 deg) and 20 registered 15 of 20 (docs/sfm.md).
TEST(IncrementalMapper, OpencvFocalAndDistortionUnknown) {
  const Reconstruction truth =
      RenderedTruth("opencv_square", "--views 30 --image-size 640x480 --seed 8 --points-per-view 300 "
                                     "--camera-model OPENCV --camera-params 520,520,320,240,-0.12,0.03,0.0005,-0.0004");
  const auto scene = CachedNoisyVerifiedMatches("m4s", truth, kSigmaPx, kOutlierRatio, false, 4);
  MapperInput input;
  input.features = &scene.features;
  input.geometries = &scene.geometries;
  for (const auto& [id, camera] : truth.cameras) {
    input.cameras[id] = Camera::CreateDefault(id, CameraModelId::kOpenCV, 1.2 * 640, 640, 480);
  }
  const MapperResult result = Map(input);
  ExpectAccurate(result, truth, "opencv_focal_and_distortion_unknown");
  const Camera& estimated = result.models.at(0).cameras.begin()->second;
  const Camera& actual = truth.cameras.begin()->second;
  EXPECT_NEAR(estimated.params[0], actual.params[0], 0.01 * actual.params[0]);
  EXPECT_EQ(estimated.params[1], estimated.params[0]);  // Started equal, tied.
  EXPECT_NEAR(estimated.params[4], actual.params[4], 0.02);
}

TEST(IncrementalMapper, FocalUnknownSimpleRadial) {
  const Reconstruction truth = RenderedTruth("orbit30", Orbit30());
  const auto scene = CachedNoisyVerifiedMatches("m5", truth, kSigmaPx, kOutlierRatio, false, 5);
  MapperInput input;
  input.features = &scene.features;
  input.geometries = &scene.geometries;
  for (const auto& [id, camera] : truth.cameras) {
    input.cameras[id] = Camera::CreateDefault(id, CameraModelId::kSimpleRadial, 1.2 * 640, 640, 480);
  }
  const MapperResult result = Map(input);
  ExpectAccurate(result, truth, "focal_unknown");
  EXPECT_NEAR(result.models.at(0).cameras.begin()->second.params[0], truth.cameras.begin()->second.params[0], 5.0);
}

// Keypoints of unequal precision, as SIFT's (localization error in
// proportion to scale): every third keypoint of the orbit gets scale 6 and 6
// times the noise (3 px); the rest scale 1 and the scene's 0.5 px. Weighting
// by 1 / scale (the default) is the maximum-likelihood estimate and must beat
// weighing all alike (the test can fail: it compares the two).
TEST(IncrementalMapper, ScaleWeightsBeatUniformWeightsOnUnequalKeypoints) {
  const Reconstruction truth = RenderedTruth("orbit30", Orbit30());
  auto scene = CachedNoisyVerifiedMatches("m1", truth, kSigmaPx, kOutlierRatio, true, 1);
  auto rng = test::TestRng();
  std::normal_distribution<double> extra(0.0, std::sqrt(6.0 * 6.0 - 1.0) * kSigmaPx);
  for (auto& [image_id, keypoints] : scene.features.images) {
    keypoints.has_shape = true;
    for (size_t k = 0; k < keypoints.keypoints.size(); ++k) {
      Keypoint& keypoint = keypoints.keypoints[k];
      keypoint.scale = k % 3 == 0 ? 6.0 : 1.0;
      if (k % 3 == 0) keypoint.xy += test::DrawVector2(extra, rng);
    }
  }
  IncrementalMapperOptions options;
  const MapperResult weighted = Map(KnownCameras(truth, scene), 2, options);
  options.weight_by_keypoint_scale = false;
  const MapperResult uniform = Map(KnownCameras(truth, scene), 2, options);
  ExpectAccurate(weighted, truth, "scale_weights");
  ASSERT_EQ(uniform.models.size(), 1u);
  const ModelComparison w = CompareWithTruth(weighted.models[0], truth);
  const ModelComparison u = CompareWithTruth(uniform.models[0], truth);
  std::printf("scale weights: median rotation %.4f deg, AUC@1 %.4f; uniform: %.4f deg, %.4f\n",
              w.median_rotation_error_deg, w.auc[0], u.median_rotation_error_deg, u.auc[0]);
  EXPECT_LT(w.median_rotation_error_deg, 0.8 * u.median_rotation_error_deg);
}

// COLMAP's ignore_two_view_tracks: no point starts from a keypoint whose one
// correspondence has no other, except the initial pair's (triangulated
// whole); without the option such points exist (the test can fail).
TEST(IncrementalMapper, IgnoresTwoViewTracks) {
  const Reconstruction truth = RenderedTruth("orbit30", Orbit30());
  const auto scene = CachedNoisyVerifiedMatches("m1", truth, kSigmaPx, kOutlierRatio, true, 1);
  const CorrespondenceGraph graph = BuildCorrespondenceGraph(scene.features, scene.geometries);
  auto count_two_view_points = [&](const MapperResult& result) {
    std::set<image_t> initial;
    for (const MapperEvent& e : result.events) {
      if (e.kind == MapperEvent::Kind::kInitialPair) initial = {e.image_id, e.image_id2};
    }
    size_t n = 0;
    for (const auto& [id, point] : result.models.at(0).points3D) {
      if (point.track.size() != 2 || (initial.count(point.track[0].image_id) && initial.count(point.track[1].image_id))) {
        continue;
      }
      const auto& corrs = graph.FindCorrespondences(point.track[0].image_id, point.track[0].point2D_idx);
      n += corrs.size() == 1 && graph.FindCorrespondences(corrs[0].image_id, corrs[0].point2D_idx).size() == 1;
    }
    return n;
  };
  IncrementalMapperOptions options;
  const MapperResult kept = Map(KnownCameras(truth, scene), 2, options);
  options.ignore_two_view_tracks = true;
  const MapperResult ignored = Map(KnownCameras(truth, scene), 2, options);
  ExpectAccurate(ignored, truth, "ignore_two_view_tracks");
  EXPECT_GT(count_two_view_points(kept), 0u);
  EXPECT_EQ(count_two_view_points(ignored), 0u);
}

TEST(IncrementalMapper, IdenticalForAnyThreadCount) {
  const Reconstruction truth = RenderedTruth("orbit30", Orbit30());
  const auto scene = CachedNoisyVerifiedMatches("m1", truth, kSigmaPx, kOutlierRatio, true, 1);
  const MapperResult one = Map(KnownCameras(truth, scene), 1);
  const MapperResult three = Map(KnownCameras(truth, scene), 3);
  ASSERT_EQ(one.models.size(), three.models.size());
  for (size_t m = 0; m < one.models.size(); ++m) {
    std::vector<std::string> differences;
    EXPECT_TRUE(ReconstructionsEqual(one.models[m], three.models[m], 0, &differences))
        << (differences.empty() ? "" : differences[0]);
  }
}

TEST(IncrementalMapper, TwoScenesGiveTwoModels) {
  const Reconstruction orbit = RenderedTruth("orbit30", Orbit30());
  const Reconstruction duck = RenderedTruth("duck", Duck());
  auto a = CachedNoisyVerifiedMatches("m1", orbit, kSigmaPx, kOutlierRatio, true, 1);
  const auto b = CachedNoisyVerifiedMatches("m8", duck, kSigmaPx, kOutlierRatio, true, 8, 1000);
  // Both scenes' truth cameras have id 1: the duck's becomes camera 2.
  for (auto& [id, image] : b.features.images) {
    ImageKeypoints copy = image;
    copy.camera_id = 2;
    copy.name = "duck/" + copy.name;
    a.features.images[id] = copy;
  }
  a.features.pairs.insert(a.features.pairs.end(), b.features.pairs.begin(), b.features.pairs.end());
  a.geometries.insert(a.geometries.end(), b.geometries.begin(), b.geometries.end());
  MapperInput input;
  input.features = &a.features;
  input.geometries = &a.geometries;
  input.cameras[1] = orbit.cameras.at(1);
  input.cameras[2] = duck.cameras.at(1);
  input.cameras[2].camera_id = 2;
  input.fixed_cameras = {1, 2};
  input.cameras_with_prior_focal_length = {1, 2};
  const MapperResult result = Map(input);
  ASSERT_EQ(result.models.size(), 2u);
  EXPECT_EQ(result.models[0].images.size(), orbit.images.size());  // Largest first.
  EXPECT_EQ(result.models[1].images.size(), duck.images.size());
  // Each model against its own truth (the duck's names carry the prefix).
  Reconstruction duck_truth = duck;
  for (auto& [id, image] : duck_truth.images) image.name = "duck/" + image.name;
  const std::vector<std::pair<const Reconstruction*, const Reconstruction*>> model_and_truth = {
      {&result.models[0], &orbit}, {&result.models[1], &duck_truth}};
  for (const auto& [model, truth] : model_and_truth) {
    const ModelComparison c = CompareWithTruth(*model, *truth);
    EXPECT_EQ(c.num_common_images, truth->images.size());
    EXPECT_LT(c.median_rotation_error_deg, kMaxMedianRotationErrorDeg);
    EXPECT_LT(c.median_center_error_relative, kMaxMedianCenterErrorRelative);
  }
}

// A first model that cannot grow must not keep its images from a later,
// larger one. Three neighbouring views of the orbit become an island
// whose model is stuck at 3 images: their pairs keep every inlier (and are
// tried first: every other pair loses half of its inliers), while their
// pairs with the other views keep only the matches of points that one island
// view alone sees, so no point the island triangulates is seen outside it.
// Kept as it was, that model held its 3 views away from the model of the
// others; set aside, the larger model takes the island's outer views in
// (by the points they share with the rest).
TEST(IncrementalMapper, AStuckSmallModelLeavesItsImagesToALargerOne) {
  const Reconstruction truth = RenderedTruth("orbit30", Orbit30());
  auto scene = CachedNoisyVerifiedMatches("m1", truth, kSigmaPx, kOutlierRatio, true, 1);
  std::vector<image_t> ids;
  for (const auto& [id, image] : truth.images) ids.push_back(id);
  const std::set<image_t> island = {ids[10], ids[11], ids[12]};
  auto island_views = [&](image_t image_id, uint32_t point2D_idx) {
    const point3D_t point_id = truth.images.at(image_id).points2D.at(point2D_idx).point3D_id;
    size_t n = 0;
    for (const TrackElement& e : truth.points3D.at(point_id).track) n += island.count(e.image_id);
    return n;
  };
  for (TwoViewGeometry& g : scene.geometries) {
    const bool in1 = island.count(g.image_id1) > 0, in2 = island.count(g.image_id2) > 0;
    if (in1 && in2) continue;
    std::vector<FeatureMatch> kept;
    for (size_t k = 0; k < g.inlier_matches.size(); ++k) {
      const FeatureMatch& m = g.inlier_matches[k];
      const bool keep = in1   ? island_views(g.image_id1, m.point2D_idx1) == 1
                        : in2 ? island_views(g.image_id2, m.point2D_idx2) == 1
                              : k % 2 == 0;
      if (keep) kept.push_back(m);
    }
    g.inlier_matches = std::move(kept);
  }
  const MapperResult result = Map(KnownCameras(truth, scene));
  ASSERT_FALSE(result.models.empty());
  const Reconstruction& largest = result.models[0];
  const auto set_aside = std::count_if(result.events.begin(), result.events.end(), [](const MapperEvent& e) {
    return e.kind == MapperEvent::Kind::kModelSetAside && e.num_registered == 3;
  });
  EXPECT_GE(set_aside, 1) << "the island's model was not the stuck first one: the test no longer tests the rule";
  EXPECT_TRUE(largest.images.count(ids[10]) && largest.images.count(ids[12])) << largest.images.size() << " images";
  EXPECT_GE(largest.images.size(), truth.images.size() - 1);
  const ModelComparison c = CompareWithTruth(largest, truth);
  EXPECT_LT(c.median_rotation_error_deg, kMaxMedianRotationErrorDeg);
}

TEST(IncrementalMapper, FailsWithOneImage) {
  FeatureMatches features;
  features.images[1].image_id = 1;
  features.images[1].camera_id = 1;
  features.images[1].name = "a.png";
  features.images[1].keypoints.resize(10);
  std::vector<TwoViewGeometry> geometries;
  MapperInput input;
  input.features = &features;
  input.geometries = &geometries;
  input.cameras[1] = Camera::CreateDefault(1, CameraModelId::kSimpleRadial, 768, 640, 480);
  MapperResult result;
  std::string error;
  EXPECT_FALSE(RunIncrementalMapper(IncrementalMapperOptions(), input, &result, &error));
  EXPECT_NE(error.find("at least two images"), std::string::npos) << error;
  EXPECT_TRUE(result.models.empty());
}

// Unrelated images: matches between two different scenes' images are random
// (outliers only), verification finds no geometry.
TEST(IncrementalMapper, FailsWithUnrelatedImages) {
  const Reconstruction truth = RenderedTruth("orbit30", Orbit30());
  auto scene = CachedNoisyVerifiedMatches("m1", truth, kSigmaPx, kOutlierRatio, true, 1);
  std::mt19937_64 rng(3);
  for (ImagePairMatches& pair : scene.features.pairs) {
    const size_t n1 = scene.features.images.at(pair.image_id1).keypoints.size();
    const size_t n2 = scene.features.images.at(pair.image_id2).keypoints.size();
    for (FeatureMatch& m : pair.matches) m = {static_cast<uint32_t>(rng() % n1), static_cast<uint32_t>(rng() % n2)};
  }
  // Outlier-only data runs every RANSAC to its trial cap: a small cap keeps
  // the test short (no geometry is found either way).
  TwoViewGeometryOptions options;
  options.ransac.max_num_trials = 200;
  scene.geometries = VerifyPairs(options, 2, scene.features, truth.cameras, nullptr);
  MapperResult result;
  std::string error;
  EXPECT_FALSE(RunIncrementalMapper(IncrementalMapperOptions(), KnownCameras(truth, scene), &result, &error));
  EXPECT_FALSE(error.empty());
  EXPECT_TRUE(result.models.empty());
}

// Every pair verified DEGENERATE (no inliers): nothing to start from.
TEST(IncrementalMapper, FailsWhenAllPairsDegenerate) {
  const Reconstruction truth = RenderedTruth("orbit30", Orbit30());
  auto scene = CachedNoisyVerifiedMatches("m1", truth, kSigmaPx, kOutlierRatio, true, 1);
  for (TwoViewGeometry& g : scene.geometries) g.config = TwoViewConfig::kDegenerate, g.inlier_matches.clear();
  MapperResult result;
  std::string error;
  EXPECT_FALSE(RunIncrementalMapper(IncrementalMapperOptions(), KnownCameras(truth, scene), &result, &error));
  EXPECT_NE(error.find("degenerate"), std::string::npos) << error;
  EXPECT_TRUE(result.models.empty());
}

}  // namespace
}  // namespace mvg
