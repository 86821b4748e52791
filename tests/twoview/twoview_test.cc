// Two-view geometry, absolute pose, tracks and track triangulation on
// synthetic data with known answers.
#include <gtest/gtest.h>

#include <set>

#include "lib/geometry/rotation.h"
#include "lib/optim/refine.h"
#include "lib/estimators/absolute_pose.h"
#include "lib/sfm/jobs.h"
#include "lib/sfm/track_triangulation.h"
#include "lib/sfm/tracks.h"
#include "lib/estimators/two_view_geometry.h"
#include "tests/robust/synthetic.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

// Two rigid motions in one pair (a moving object before a static scene):
// one geometry by default, MULTIPLE with both sets of inliers with
// multiple_models.
TEST(TwoViewGeometry, MultipleModels) {
  auto rng = test::TestRng();
  const auto scene = synthetic::MakeTwoViewProblem(rng, 300, 0.2, 0.5);
  const auto object = synthetic::MakeTwoViewProblem(rng, 150, 0.0, 0.5);
  std::vector<Eigen::Vector2d> k1 = scene.keypoints1, k2 = scene.keypoints2;
  std::vector<FeatureMatch> matches = scene.matches;
  std::vector<int> owner(scene.matches.size());  // 0 outlier, 1 scene, 2 object
  for (size_t i = 0; i < owner.size(); ++i) owner[i] = scene.is_inlier[i] ? 1 : 0;
  for (size_t i = 0; i < object.keypoints1.size(); ++i) {
    matches.push_back({static_cast<uint32_t>(k1.size()), static_cast<uint32_t>(k2.size())});
    k1.push_back(object.keypoints1[i]);
    k2.push_back(object.keypoints2[i]);
    owner.push_back(2);
  }
  TwoViewGeometryOptions options;
  options.max_error_px = 2.0;
  const TwoViewGeometry single =
      EstimateTwoViewGeometry(options, &scene.camera1, k1, &scene.camera2, k2, matches);
  EXPECT_EQ(single.config, TwoViewConfig::kCalibrated);
  EXPECT_LT(RotationErrorDeg(single.cam2_from_cam1.rotation, scene.cam2_from_cam1.rotation), 0.5);
  options.multiple_models = true;
  const TwoViewGeometry multiple =
      EstimateTwoViewGeometry(options, &scene.camera1, k1, &scene.camera2, k2, matches);
  ASSERT_EQ(multiple.config, TwoViewConfig::kMultiple);
  // The first model is the larger (the scene's); the inliers are both sets.
  EXPECT_LT(RotationErrorDeg(multiple.cam2_from_cam1.rotation, scene.cam2_from_cam1.rotation), 0.5);
  size_t of_scene = 0, of_object = 0;
  std::set<std::pair<uint32_t, uint32_t>> unique;
  for (const FeatureMatch& m : multiple.inlier_matches) {
    unique.insert({m.point2D_idx1, m.point2D_idx2});
    const int o = owner[m.point2D_idx1];
    of_scene += o == 1;
    of_object += o == 2;
  }
  EXPECT_EQ(unique.size(), multiple.inlier_matches.size());
  EXPECT_GE(of_scene, 0.95 * 240);
  EXPECT_GE(of_object, 0.95 * 150);
  EXPECT_LE(multiple.inlier_matches.size() - of_scene - of_object, 5u);
  // Deterministic.
  const TwoViewGeometry again = EstimateTwoViewGeometry(options, &scene.camera1, k1, &scene.camera2, k2, matches);
  EXPECT_EQ(again.inlier_matches.size(), multiple.inlier_matches.size());
  EXPECT_EQ(again.cam2_from_cam1.translation, multiple.cam2_from_cam1.translation);
  // A single motion stays single.
  const TwoViewGeometry one = EstimateTwoViewGeometry(options, &scene.camera1, scene.keypoints1, &scene.camera2,
                                                      scene.keypoints2, scene.matches);
  EXPECT_EQ(one.config, TwoViewConfig::kCalibrated);
}

TEST(TwoViewGeometry, CalibratedWithOutliers) {
  auto rng = test::TestRng();
  for (double outliers : {0.0, 0.3, 0.6}) {
    const auto problem = synthetic::MakeTwoViewProblem(rng, 500, outliers, 0.5);
    for (TwoViewMethod method : {TwoViewMethod::kAuto, TwoViewMethod::kFivePoint, TwoViewMethod::kEightPoint,
                                 TwoViewMethod::kSevenPoint}) {
      TwoViewGeometryOptions options;
      options.method = method;
      options.max_error_px = 2.0;
      TwoViewStats stats;
      const TwoViewGeometry g = EstimateTwoViewGeometry(options, &problem.camera1, problem.keypoints1, &problem.camera2,
                                                        problem.keypoints2, problem.matches, &stats);
      ASSERT_EQ(g.config, TwoViewConfig::kCalibrated) << outliers << " method " << int(method);
      size_t true_inliers = 0, false_inliers = 0;
      for (const FeatureMatch& m : g.inlier_matches) {
        (problem.is_inlier[m.point2D_idx1] ? true_inliers : false_inliers)++;
      }
      // Within the noise floor: the refinement started at the truth on the
      // true inliers only.
      std::vector<Eigen::Vector2d> n1, n2;
      for (size_t i = 0; i < problem.matches.size(); ++i) {
        if (!problem.is_inlier[i]) continue;
        n1.push_back(problem.camera1.CamFromImg(problem.keypoints1[i]).hnormalized());
        n2.push_back(problem.camera2.CamFromImg(problem.keypoints2[i]).hnormalized());
      }
      Rigid3d oracle = problem.cam2_from_cam1;
      RefineOptions refine;
      refine.loss = LossFunctionType::kTrivial;
      ASSERT_TRUE(RefineRelativePose(refine, n1, n2, &oracle));
      const double oracle_error = RotationErrorDeg(oracle.rotation, problem.cam2_from_cam1.rotation);
      const double error = RotationErrorDeg(g.cam2_from_cam1.rotation, problem.cam2_from_cam1.rotation);
      EXPECT_LT(error, 1.2 * oracle_error + 0.01) << outliers << " method " << int(method) << " oracle " << oracle_error;
      EXPECT_LT(error, 0.5);
      std::printf("outliers %.1f method %d: rotation error %.4f deg (oracle %.4f), %zu true and %zu false inliers\n", outliers, int(method), error, oracle_error, true_inliers, false_inliers);
      EXPECT_LT(AngleBetweenDeg(g.cam2_from_cam1.translation, problem.cam2_from_cam1.translation), 1.0);
      const size_t num_true = std::count(problem.is_inlier.begin(), problem.is_inlier.end(), 1);
      EXPECT_GE(true_inliers, 0.97 * num_true);
      EXPECT_LE(false_inliers, 0.03 * (500 - num_true) + 2);
      EXPECT_EQ(g.num_in_front, g.inlier_matches.size());
      EXPECT_NEAR(g.cam2_from_cam1.translation.norm(), 1, 1e-9);
    }
  }
}

TEST(TwoViewGeometry, DeterministicForSeed) {
  auto rng = test::TestRng();
  const auto problem = synthetic::MakeTwoViewProblem(rng, 300, 0.4, 0.5);
  TwoViewGeometryOptions options;
  options.ransac.random_seed = 5;
  const auto a = EstimateTwoViewGeometry(options, &problem.camera1, problem.keypoints1, &problem.camera2,
                                         problem.keypoints2, problem.matches);
  const auto b = EstimateTwoViewGeometry(options, &problem.camera1, problem.keypoints1, &problem.camera2,
                                         problem.keypoints2, problem.matches);
  EXPECT_EQ(a.E, b.E);
  EXPECT_EQ(a.inlier_matches, b.inlier_matches);
  EXPECT_EQ(a.cam2_from_cam1.translation, b.cam2_from_cam1.translation);
}

TEST(TwoViewGeometry, UncalibratedPanoramicPlanarAndDegenerate) {
  auto rng = test::TestRng();
  const auto problem = synthetic::MakeTwoViewProblem(rng, 300, 0.3, 0.5);
  TwoViewGeometryOptions options;
  // No cameras: F only.
  const auto uncal = EstimateTwoViewGeometry(options, nullptr, problem.keypoints1, nullptr, problem.keypoints2,
                                             problem.matches);
  EXPECT_EQ(uncal.config, TwoViewConfig::kUncalibrated);
  EXPECT_GE(uncal.inlier_matches.size(), 200u);
  options.method = TwoViewMethod::kFivePoint;
  EXPECT_THROW(EstimateTwoViewGeometry(options, nullptr, problem.keypoints1, nullptr, problem.keypoints2, problem.matches),
               std::invalid_argument);
  options.method = TwoViewMethod::kAuto;

  // Pure rotation: panoramic, with the rotation.
  const Camera camera = Camera::Create(1, CameraModelId::kSimplePinhole, 640, 480, {500, 320, 240});
  const Eigen::Quaterniond rotation = synthetic::SmallRotation(rng, 10);
  std::vector<Eigen::Vector2d> k1, k2;
  std::vector<FeatureMatch> matches;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d xy = test::UniformVector2(rng, {0, 0}, {640, 480});
    const auto xy2 = camera.ImgFromCam(rotation * camera.CamFromImg(xy));
    if (!xy2) continue;
    matches.push_back({uint32_t(k1.size()), uint32_t(k1.size())});
    k1.push_back(xy + synthetic::PixelNoise(rng, 0.3));
    k2.push_back(*xy2 + synthetic::PixelNoise(rng, 0.3));
  }
  const auto pano = EstimateTwoViewGeometry(options, &camera, k1, &camera, k2, matches);
  EXPECT_EQ(pano.config, TwoViewConfig::kPanoramic);
  EXPECT_LT(RotationErrorDeg(pano.cam2_from_cam1.rotation, rotation), 0.2);
  EXPECT_EQ(pano.cam2_from_cam1.translation.norm(), 0);

  // A plane seen with translation: planar.
  const Rigid3d cam2_from_cam1(synthetic::SmallRotation(rng, 5), Eigen::Vector3d(0.5, 0.1, 0));
  k1.clear();
  k2.clear();
  matches.clear();
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d xy = test::UniformVector2(rng, {0, 0}, {640, 480});
    const Eigen::Vector3d ray = camera.CamFromImg(xy);
    const Eigen::Vector3d X = ray * (4.0 / ray.z());  // The plane z = 4.
    const auto xy2 = camera.ImgFromCam(cam2_from_cam1 * X);
    if (!xy2) continue;
    matches.push_back({uint32_t(k1.size()), uint32_t(k1.size())});
    k1.push_back(xy + synthetic::PixelNoise(rng, 0.3));
    k2.push_back(*xy2 + synthetic::PixelNoise(rng, 0.3));
  }
  const auto planar = EstimateTwoViewGeometry(options, &camera, k1, &camera, k2, matches);
  EXPECT_EQ(planar.config, TwoViewConfig::kPlanar);
  EXPECT_LT(RotationErrorDeg(planar.cam2_from_cam1.rotation, cam2_from_cam1.rotation), 0.5);

  // Pure noise: degenerate, no inliers.
  for (auto& k : k2) k = test::UniformVector2(rng, {0, 0}, {640, 480});
  const auto noise = EstimateTwoViewGeometry(options, &camera, k1, &camera, k2, matches);
  EXPECT_EQ(noise.config, TwoViewConfig::kDegenerate);
  EXPECT_TRUE(noise.inlier_matches.empty());
  // Too few matches.
  const std::vector<FeatureMatch> few(matches.begin(), matches.begin() + 5);
  EXPECT_EQ(EstimateTwoViewGeometry(options, &camera, k1, &camera, k2, few).config, TwoViewConfig::kDegenerate);
}

// Points on a 3D line fit a whole family of E (and of H): the member
// RANSAC picks explains a few outliers too, which must not pass for the
// width that would fix the pose (#16: one build's rounding gave a pair 179
// degrees off). Every draw is DEGENERATE; the same line with half the
// inliers off it fixes the pose, and gets it (with an eighth off, H explains
// most of E's inliers and COLMAP's rule makes the pair PLANAR).
TEST(TwoViewGeometry, PointsOnALineAreDegenerateWhateverTheOutliersFit) {
  auto rng = test::TestRng();
  const Camera camera = Camera::Create(1, CameraModelId::kSimplePinhole, 640, 480, {500, 320, 240});
  TwoViewGeometryOptions options;
  const int num_trials = 20;
  for (int trial = 0; trial < num_trials; ++trial) {
    const Eigen::Quaterniond rotation = synthetic::SmallRotation(rng, 10);
    const double ty = synthetic::Uniform(rng, -0.3, 0.3);
    const Rigid3d cam2_from_cam1(rotation, Eigen::Vector3d(1, ty, 0.1).normalized());
    const Eigen::Vector3d middle = test::UniformVector3(rng, {-0.5, -0.5, 6}, {0.5, 0.5, 6});
    const Eigen::Vector3d direction = test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1}).normalized();
    for (const int num_off_line : {0, 120}) {
      SCOPED_TRACE("trial " + std::to_string(trial) + ", " + std::to_string(num_off_line) + " points off the line");
      std::vector<Eigen::Vector2d> k1, k2;
      std::vector<FeatureMatch> matches;
      int num_off = 0;
      for (int i = 0; i < 1000 && matches.size() < 300; ++i) {
        Eigen::Vector2d xy1, xy2;
        if (i % 5 == 0) {  // an outlier: 20%
          xy1 = test::UniformVector2(rng, {0, 0}, {640, 480});
          xy2 = test::UniformVector2(rng, {0, 0}, {640, 480});
        } else {
          const bool off = num_off < num_off_line;
          const Eigen::Vector3d X = off ? test::UniformVector3(rng, {-3, -2, 4}, {3, 2, 9})
                                        : Eigen::Vector3d(middle + 2 * synthetic::Uniform(rng, -1, 1) * direction);
          const auto p1 = camera.ImgFromCam(X), p2 = camera.ImgFromCam(cam2_from_cam1 * X);
          if (X.z() <= 0 || (cam2_from_cam1 * X).z() <= 0 || !p1 || !p2 || p1->x() < 0 || p1->x() > 640 ||
              p1->y() < 0 || p1->y() > 480 || p2->x() < 0 || p2->x() > 640 || p2->y() < 0 || p2->y() > 480) {
            continue;
          }
          num_off += off;
          xy1 = *p1 + synthetic::PixelNoise(rng, 0.5);
          xy2 = *p2 + synthetic::PixelNoise(rng, 0.5);
        }
        matches.push_back({uint32_t(k1.size()), uint32_t(k1.size())});
        k1.push_back(xy1);
        k2.push_back(xy2);
      }
      ASSERT_EQ(matches.size(), 300u);
      const TwoViewGeometry g = EstimateTwoViewGeometry(options, &camera, k1, &camera, k2, matches);
      if (num_off_line == 0) {
        EXPECT_EQ(g.config, TwoViewConfig::kDegenerate)
            << "rotation error " << RotationErrorDeg(g.cam2_from_cam1.rotation, cam2_from_cam1.rotation) << " deg";
      } else {
        EXPECT_EQ(g.config, TwoViewConfig::kCalibrated);
        EXPECT_LT(RotationErrorDeg(g.cam2_from_cam1.rotation, cam2_from_cam1.rotation), 1.0);
      }
    }
  }
}

TEST(TwoViewGeometry, WatermarkDetected) {
  auto rng = test::TestRng();
  const Camera camera = Camera::Create(1, CameraModelId::kSimplePinhole, 640, 480, {500, 320, 240});
  std::vector<Eigen::Vector2d> k1, k2;
  std::vector<FeatureMatch> matches;
  // A logo in the bottom-left corner, identical in both images.
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d xy = test::UniformVector2(rng, {5, 440}, {50, 475});
    matches.push_back({uint32_t(k1.size()), uint32_t(k1.size())});
    k1.push_back(xy);
    k2.push_back(xy + synthetic::PixelNoise(rng, 0.2));
  }
  TwoViewGeometryOptions options;
  const auto g = EstimateTwoViewGeometry(options, &camera, k1, &camera, k2, matches);
  EXPECT_EQ(g.config, TwoViewConfig::kWatermark);
}

TEST(AbsolutePose, AllMethodsWithOutliersAndFocalRefinement) {
  auto rng = test::TestRng();
  for (PnPMethod method : {PnPMethod::kP3P, PnPMethod::kEPnP, PnPMethod::kDlt}) {
    const auto problem = synthetic::MakePnPProblem(rng, 300, 0.5, 0.5);
    AbsolutePoseOptions options;
    options.method = method;
    const auto result = EstimateAbsolutePose(options, problem.camera, problem.points2D, problem.points3D);
    ASSERT_TRUE(result.success);
    EXPECT_LT(RotationErrorDeg(result.cam_from_world.rotation, problem.cam_from_world.rotation), 0.05);
    EXPECT_LT(result.mean_inlier_error_px, 1.0);
    size_t missed = 0;
    for (size_t i = 0; i < problem.is_inlier.size(); ++i) missed += problem.is_inlier[i] && !result.inlier_mask[i];
    EXPECT_LE(missed, 2u);
  }
  // A focal length 5% off, refined.
  const auto problem = synthetic::MakePnPProblem(rng, 300, 0.3, 0.5);
  Camera wrong = problem.camera;
  wrong.params[0] *= 1.05;
  wrong.params[1] *= 1.05;
  AbsolutePoseOptions options;
  options.max_error_px = 12;
  options.refine_focal_length = true;
  const auto result = EstimateAbsolutePose(options, wrong, problem.points2D, problem.points3D);
  ASSERT_TRUE(result.success);
  EXPECT_NEAR(result.camera.params[0], 500, 2.0);
  EXPECT_LT(RotationErrorDeg(result.cam_from_world.rotation, problem.cam_from_world.rotation), 0.1);
  // Too few correspondences: no solution, no throw.
  const std::vector<Eigen::Vector2d> two(problem.points2D.begin(), problem.points2D.begin() + 2);
  const std::vector<Eigen::Vector3d> two3(problem.points3D.begin(), problem.points3D.begin() + 2);
  EXPECT_FALSE(EstimateAbsolutePose(options, problem.camera, two, two3).success);
  EXPECT_THROW(EstimateAbsolutePose(options, problem.camera, two, problem.points3D), std::invalid_argument);
}

const std::vector<std::vector<double>>& WithoutLastPair(const std::vector<std::vector<double>>& costs) {
  static std::vector<std::vector<double>> wrong;
  wrong = costs;
  wrong.pop_back();
  return wrong;
}

TEST(Tracks, UnionFindJoinsChainsAndSplitsConflicts) {
  // Image 1 kp 0 <-> image 2 kp 0 <-> image 3 kp 0: one track of three.
  // Image 1 kp 1 <-> image 2 kp 1, image 2 kp 1 <-> image 3 kp 1, and
  // image 3 kp 1 <-> image 1 kp 2: a conflict (two keypoints of image 1).
  std::vector<ImagePairMatches> pairs = {
      {1, 2, {{0, 0}, {1, 1}, {5, 5}}},
      {2, 3, {{0, 0}, {1, 1}}},
      {3, 1, {{1, 2}}},
  };
  TrackBuildStats stats;
  const auto tracks = BuildTracks(TrackBuildOptions(), pairs, &stats);
  EXPECT_EQ(stats.num_conflicting_components, 1u);
  EXPECT_EQ(stats.num_rejected_matches, 1u);
  ASSERT_EQ(tracks.size(), 3u);
  // Sorted by first element.
  EXPECT_EQ(tracks[0], (std::vector<TrackElement>{{1, 0}, {2, 0}, {3, 0}}));
  EXPECT_EQ(tracks[1], (std::vector<TrackElement>{{1, 1}, {2, 1}, {3, 1}}));
  EXPECT_EQ(tracks[2], (std::vector<TrackElement>{{1, 5}, {2, 5}}));
  for (const auto& track : tracks) {
    std::set<image_t> images;
    for (const auto& e : track) images.insert(e.image_id);
    EXPECT_EQ(images.size(), track.size());
  }
  TrackBuildOptions drop;
  drop.split_conflicts = false;
  EXPECT_EQ(BuildTracks(drop, pairs).size(), 2u);

  // A true track over images 1..4 (keypoint 0 everywhere) and one chance
  // match (1:0 <-> 2:9) listed first with the lowest cost: it closes no
  // triangle, so the split keeps the true track whole and drops it.
  std::vector<ImagePairMatches> chance = {{1, 2, {{0, 9}, {0, 0}}}, {1, 3, {{0, 0}}}, {1, 4, {{0, 0}}},
                                          {2, 3, {{0, 0}}},         {2, 4, {{0, 0}}}, {3, 4, {{0, 0}}}};
  const std::vector<std::vector<double>> costs = {{0.0, 1.0}, {1.0}, {1.0}, {1.0}, {1.0}, {1.0}};
  const auto split = BuildTracks(TrackBuildOptions(), chance, &stats, &costs);
  ASSERT_EQ(split.size(), 1u);
  EXPECT_EQ(split[0], (std::vector<TrackElement>{{1, 0}, {2, 0}, {3, 0}, {4, 0}}));
  EXPECT_EQ(stats.num_rejected_matches, 1u);
  EXPECT_THROW(BuildTracks(TrackBuildOptions(), chance, &stats, &WithoutLastPair(costs)), std::invalid_argument);
}

TEST(TrackTriangulation, MethodsFiltersAndThreadsAgree) {
  auto rng = test::TestRng();
  Reconstruction reconstruction;
  reconstruction.cameras[1] = Camera::Create(1, CameraModelId::kSimpleRadial, 640, 480, {500, 320, 240, -0.02});
  std::vector<Eigen::Vector3d> truth;
  for (int i = 0; i < 200; ++i) {
    truth.push_back(test::UniformVector3(rng, {-1, -1, -1}, {1, 1, 1}));
  }
  for (image_t id = 1; id <= 4; ++id) {
    Image image;
    image.image_id = id;
    image.camera_id = 1;
    image.name = std::to_string(id);
    image.cam_from_world = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1.5 - id, 0, 6));
    for (const auto& X : truth) {
      Point2D p;
      p.xy = *reconstruction.cameras[1].ImgFromCam(image.cam_from_world * X) + synthetic::PixelNoise(rng, 0.3);
      image.points2D.push_back(p);
    }
    reconstruction.images[id] = image;
  }
  // An outlier observation on track 0 and a too-narrow track (two images
  // of the same centre would be degenerate: use a far point instead).
  reconstruction.images[2].points2D[0].xy += Eigen::Vector2d(30, -20);
  std::vector<std::vector<TrackElement>> tracks;
  for (uint32_t i = 0; i < truth.size(); ++i) tracks.push_back({{1, i}, {2, i}, {3, i}, {4, i}});
  for (TriangulationMethod method : {TriangulationMethod::kDlt, TriangulationMethod::kMidpoint, TriangulationMethod::kOptimal}) {
    for (int threads : {1, 2}) {
      Reconstruction r = reconstruction;
      TrackTriangulationOptions options;
      options.method = method;
      options.num_threads = threads;
      const auto stats = TriangulateTracks(options, tracks, &r);
      EXPECT_EQ(stats.num_points, truth.size());
      EXPECT_EQ(stats.num_dropped_observations, 1u);
      EXPECT_EQ(r.points3D.begin()->second.track.size(), 3u);
      double max_error = 0;
      size_t k = 0;
      for (const auto& [id, point] : r.points3D) max_error = std::max(max_error, (point.xyz - truth[k++]).norm());
      EXPECT_LT(max_error, 0.05) << int(method);
      EXPECT_EQ(r.Validate(), "");
    }
  }
  // Two-view optimal triangulation without refinement is still accurate.
  {
    Reconstruction r = reconstruction;
    TrackTriangulationOptions options;
    options.method = TriangulationMethod::kOptimal;
    options.refine = false;
    std::vector<std::vector<TrackElement>> pairs_only;
    for (uint32_t i = 1; i < truth.size(); ++i) pairs_only.push_back({{1, i}, {4, i}});
    const auto stats = TriangulateTracks(options, pairs_only, &r);
    EXPECT_EQ(stats.num_points, truth.size() - 1);
  }
  // A minimum angle above what the rig gives rejects everything.
  Reconstruction r = reconstruction;
  TrackTriangulationOptions options;
  options.min_tri_angle_deg = 60;
  const auto stats = TriangulateTracks(options, tracks, &r);
  EXPECT_EQ(stats.num_points, 0u);
  EXPECT_EQ(stats.num_rejected_angle, truth.size());
  // Bad element.
  EXPECT_THROW(TriangulateTracks(TrackTriangulationOptions(), {{{9, 0}, {1, 0}}}, &r), std::invalid_argument);
}

// The job's options check their own fields and the nested triangulation's;
// 0 threads is every core.
TEST(TriangulateJob, OptionsCheckNamesTheField) {
  const auto expect_throw = [](const TriangulateJobOptions& options, const std::string& prefix) {
    try {
      options.Check();
      ADD_FAILURE() << "no exception for " << prefix;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).find(prefix), 0u) << e.what();
    }
  };
  TriangulateJobOptions options;
  EXPECT_EQ(options.triangulation.num_threads, 0);
  EXPECT_NO_THROW(options.Check());
  options.max_epipolar_error_px = 0;
  expect_throw(options, "TriangulateJobOptions: max_epipolar_error_px must be > 0");
  options = TriangulateJobOptions();
  options.tracks.min_track_length = 1;
  expect_throw(options, "TriangulateJobOptions: min_track_length must be >= 2");
  options = TriangulateJobOptions();
  options.triangulation.max_reprojection_error_px = -1;
  expect_throw(options, "TrackTriangulationOptions: max_reprojection_error_px must be > 0");
  options = TriangulateJobOptions();
  options.triangulation.num_threads = -1;
  expect_throw(options, "TrackTriangulationOptions: num_threads must be >= 0");
}

// A geometries file naming an image that the matches file does not have is
// an error, not silently dropped (#16).
TEST(TriangulateModel, GeometryNamingAnUnknownImageIsAnError) {
  Reconstruction model;
  model.cameras[1] = Camera::Create(1, CameraModelId::kSimplePinhole, 640, 480, {500, 320, 240});
  FeatureMatches features;
  for (image_t id : {1u, 2u}) {
    Image image;
    image.image_id = id;
    image.camera_id = 1;
    image.name = "n" + std::to_string(id);
    image.cam_from_world.translation = Eigen::Vector3d(id, 0, 0);
    model.images[id] = image;
    ImageKeypoints& keypoints = features.images[id];
    keypoints.image_id = id;
    keypoints.camera_id = 1;
    keypoints.name = image.name;
    keypoints.keypoints.resize(3);
  }
  TwoViewGeometry geometry;
  geometry.image_id1 = 1;
  geometry.image_id2 = 7;
  geometry.config = TwoViewConfig::kCalibrated;
  geometry.inlier_matches = {{0, 0}};
  TriangulateJobStats stats;
  std::string error;
  const std::vector<TwoViewGeometry> geometries = {geometry};
  EXPECT_FALSE(TriangulateModel(TriangulateJobOptions(), features, &geometries, &model, &stats, &error));
  EXPECT_EQ(error, "geometry of pair (1, 7) names image 7, which the matches file does not have");
}

}  // namespace
}  // namespace mvg
