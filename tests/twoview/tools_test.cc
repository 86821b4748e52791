// End-to-end tests of mvg-essential, mvg-pnp and mvg-triangulate: the
// binaries run as a user would on a synthetic scene whose ground-truth
// tracks became keypoints (0.5 px noise) and matches (30% outliers).
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "lib/io/colmap_model.h"
#include "lib/optim/refine.h"
#include "lib/io/features.h"
#include "tests/test_util.h"
#include "tests/twoview/synthetic_scene.h"

namespace mvg {
namespace {

using test::RunCommand;
using test::ToolPath;

struct SceneDir {
  synthetic::Scene scene;
  std::string dir;
};

SceneDir MakeSceneDir(int num_images = 10, int num_points = 2000) {
  SceneDir s;
  synthetic::SceneOptions options;
  options.seed = 1;
  options.num_images = num_images;
  options.num_points = num_points;
  s.scene = synthetic::MakeScene(options);
  s.dir = test::MakeTempDir();
  std::string error;
  EXPECT_TRUE(synthetic::WriteScene(s.scene, s.dir, &error)) << error;
  return s;
}

struct OracleStats {
  synthetic::ErrorStats oracle;  // ML point from the truth, / extent
  synthetic::ErrorStats excess;  // |ours - truth| - |oracle - truth|, / extent
};

// For each point of `model` whose track observes a single true point: the
// least-squares (ML under Gaussian noise) point from the same observations,
// refined from the true position.
OracleStats OraclePointErrors(const synthetic::Scene& scene, const Reconstruction& model) {
  std::map<std::string, const Image*> by_name;
  for (const auto& [id, image] : scene.truth.images) by_name[image.name] = &image;
  std::vector<double> oracle, excess;
  RefineOptions refine;
  refine.loss = LossFunctionType::kTrivial;
  for (const auto& [id, point] : model.points3D) {
    std::vector<const Camera*> cameras;
    std::vector<Rigid3d> poses;
    std::vector<Eigen::Vector2d> xys;
    std::set<point3D_t> owners;
    for (const TrackElement& e : point.track) {
      const Image& image = *by_name.at(model.images.at(e.image_id).name);
      owners.insert(image.points2D.at(e.point2D_idx).point3D_id);
      cameras.push_back(&scene.truth.cameras.at(image.camera_id));
      poses.push_back(image.cam_from_world);
      xys.push_back(image.points2D.at(e.point2D_idx).xy);
    }
    if (owners.size() != 1 || *owners.begin() == kInvalidPoint3DId) continue;
    const Eigen::Vector3d truth = scene.truth.points3D.at(*owners.begin()).xyz;
    Eigen::Vector3d X = truth;
    RefinePoint3D(refine, cameras, poses, xys, &X);
    oracle.push_back((X - truth).norm() / scene.extent);
    excess.push_back(((point.xyz - truth).norm() - (X - truth).norm()) / scene.extent);
  }
  return {synthetic::Summarize(oracle), synthetic::Summarize(excess)};
}

// The three tools on a scene written to `d`, as a user runs them (2 px
// thresholds, 2 threads), each checked against the truth: every pair has a
// pose within 0.1 degrees, the triangulated points equal the ML oracle and
// no track mixes true points, every view is registered within 0.05
// degrees. Returns mvg-essential's stderr and the triangulated model.
struct ChainResult {
  std::string essential_log;
  Reconstruction triangulated;
  synthetic::ErrorStats points;
};

void RunChain(const synthetic::Scene& scene, const std::string& d, const char* label, ChainResult* out) {
  auto r = RunCommand(ToolPath("essential") + " --matches " + d + "/matches.bin --cameras " + d +
                      "/cameras.txt --out " + d + "/geometries.txt --threads 2 --max-error-px 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  out->essential_log = r.err;
  std::vector<TwoViewGeometry> geometries;
  std::string error;
  ASSERT_TRUE(ReadTwoViewGeometries(d + "/geometries.txt", &geometries, &error)) << error;
  size_t without_pose = 0;
  const auto rotation = synthetic::EvaluateGeometries(scene.truth, geometries, &without_pose);
  EXPECT_EQ(without_pose, 0u) << label;
  EXPECT_EQ(rotation.count, scene.features.pairs.size()) << label;
  // A sanity bar on the tool's output: the accuracy of every pair against its
  // own noise floor (the ML pose from its true matches) is what
  // tests/estimators/two_view_accuracy_test.cc checks. The rendered
  // courtyard's pairs with 300 true matches have floors up to 0.13 degree.
  EXPECT_LT(rotation.max, std::string(label) == "rendered" ? 0.25 : 0.1) << label;
  std::printf("%s: mvg-essential rotation error over %zu pairs: median %.4f, max %.4f deg\n", label, rotation.count,
              rotation.median, rotation.max);

  r = RunCommand(ToolPath("triangulate") + " --model " + d + "/poses_only --matches " + d + "/matches.bin --out " + d +
                 "/triangulated --threads 2 --max-epipolar-error-px 2 --max-error-px 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(ReadColmapModel(d + "/triangulated", &out->triangulated, &error)) << error;
  EXPECT_EQ(out->triangulated.Validate(), "") << label;
  size_t wrong = 0;
  out->points = synthetic::EvaluatePoints(scene.truth, scene.extent, out->triangulated, &wrong);
  std::printf("%s: mvg-triangulate %zu points (truth %zu), %zu mixing true points; error / extent: median %.4f%%, "
              "p95 %.4f%%, max %.4f%%\n", label, out->points.count, scene.truth.points3D.size(), wrong,
              100 * out->points.median, 100 * out->points.p95, 100 * out->points.max);
  // The noise floor: each point's maximum-likelihood position from the same
  // observations, refined by least squares starting at the truth. Our
  // points are as close to the truth as that, point by point.
  const auto oracle = OraclePointErrors(scene, out->triangulated);
  std::printf("%s: oracle (ML from the truth) error / extent of the %zu points with one true point: median %.4f%%, "
              "p95 %.4f%%, max %.4f%%; ours - oracle: max %.5f%%\n", label, oracle.oracle.count,
              100 * oracle.oracle.median, 100 * oracle.oracle.p95, 100 * oracle.oracle.max, 100 * oracle.excess.max);
  EXPECT_GE(oracle.oracle.count + wrong, out->points.count) << label;
  EXPECT_LT(oracle.excess.max, 1e-6) << label;

  r = RunCommand(ToolPath("pnp") + " --correspondences " + d + "/correspondences.txt --cameras " + d +
                 "/cameras.txt --out " + d + "/poses.txt --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<ImagePose> poses;
  ASSERT_TRUE(ReadPoses(d + "/poses.txt", &poses, &error)) << error;
  size_t failed = 0;
  const auto pnp = synthetic::EvaluatePoses(scene.truth, poses, &failed);
  EXPECT_EQ(failed, 0u) << label;
  EXPECT_EQ(pnp.count, scene.truth.images.size()) << label;
  EXPECT_LT(pnp.max, 0.05) << label;
  std::printf("%s: mvg-pnp rotation error: median %.4f, max %.4f deg\n", label, pnp.median, pnp.max);
}

TEST(TwoViewTools, EndToEndAccuracyOnSyntheticScene) {
  const SceneDir s = MakeSceneDir();
  const std::string& d = s.dir;
  ChainResult chain;
  ASSERT_NO_FATAL_FAILURE(RunChain(s.scene, d, "generated", &chain));
  // Every pair CALIBRATED; points within 0.1% of the extent (95% of them;
  // the rest within 0.2%: the noise floor of 0.5 px, as the oracle shows),
  // no track mixing true points.
  EXPECT_NE(chain.essential_log.find("CALIBRATED=45"), std::string::npos) << chain.essential_log;
  const Reconstruction& triangulated = chain.triangulated;
  const auto& points = chain.points;
  size_t wrong = 0;
  synthetic::EvaluatePoints(s.scene.truth, s.scene.extent, triangulated, &wrong);
  EXPECT_EQ(wrong, 0u);
  EXPECT_GE(points.count, 1990u);
  EXPECT_LT(points.median, 0.0005);
  EXPECT_LT(points.p95, 0.001);
  EXPECT_LT(points.max, 0.002);

  // mvg-pnp registering views back into the triangulated model.
  std::string error;
  std::vector<ImagePose> poses;
  size_t failed = 0;
  for (const std::string view : {"view_0.png", "view_4.png", "view_9.png"}) {
    Reconstruction without = triangulated;
    synthetic::RemoveImage(&without, view);
    const std::string model = d + "/without_" + view;
    RunCommand("mkdir -p " + model);
    ASSERT_TRUE(WriteColmapModel(without, model, ModelFormat::kBinary, &error)) << error;
    const auto r = RunCommand(ToolPath("pnp") + " --model " + model + " --matches " + d + "/matches.txt --out " + d +
                   "/registered_" + view + " --out-poses " + d + "/poses_" + view + ".txt");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ASSERT_TRUE(ReadPoses(d + "/poses_" + view + ".txt", &poses, &error)) << error;
    ASSERT_EQ(poses.size(), 1u);
    const auto registered = synthetic::EvaluatePoses(s.scene.truth, poses, &failed);
    EXPECT_EQ(failed, 0u);
    EXPECT_LT(registered.max, 0.05) << view;
    Reconstruction out;
    ASSERT_TRUE(ReadColmapModel(d + "/registered_" + view, &out, &error)) << error;
    EXPECT_EQ(out.images.size(), 10u);
    EXPECT_EQ(out.Validate(), "");
  }
}

// The same chain on a rendered scene: mvg-render's courtyard (10 orbit
// views, 1024x768, SIMPLE_RADIAL), whose ground-truth tracks become keypoints
// (0.5 px noise) and matches (30% outliers). Its floor and walls make most
// pairs PLANAR (as COLMAP classifies them), and many of its points are seen
// by two or three views only, at 10-20 m with 10-degree angles: the
// triangulation errors below are the noise floor of those points.
TEST(TwoViewTools, EndToEndOnRenderedCourtyard) {
  const std::string d = test::MakeTempDir();
  auto r = RunCommand(ToolPath("render") + " -q --views 10 --image-size 1024x768 --camera-model SIMPLE_RADIAL --camera-params 800,512,384,-0.03 "
                      "--points-per-view 300 --supersample 1 --seed 1 --out " + d + "/render");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Reconstruction rendered;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(d + "/render/gt", &rendered, &error)) << error;
  synthetic::SceneOptions options;
  options.seed = 1;
  const synthetic::Scene scene = synthetic::SceneFromTruth(rendered, options);
  ASSERT_TRUE(synthetic::WriteScene(scene, d, &error)) << error;
  ASSERT_EQ(scene.features.pairs.size(), 45u);

  ChainResult chain;
  ASSERT_NO_FATAL_FAILURE(RunChain(scene, d, "rendered", &chain));
  const Reconstruction& triangulated = chain.triangulated;
  size_t wrong = 0;
  EXPECT_GE(chain.points.count, 95 * scene.truth.points3D.size() / 100);
  EXPECT_LT(chain.points.median, 0.0005);
  synthetic::EvaluatePoints(scene.truth, scene.extent, triangulated, &wrong);
  EXPECT_LE(wrong, chain.points.count / 200);
  for (size_t length : {3, 4, 5}) {
    const auto longer = synthetic::EvaluatePoints(scene.truth, scene.extent, triangulated, &wrong, length);
    std::printf("rendered: tracks of %zu or more: %zu points, %zu mixing; median %.4f%%, p95 %.4f%%, max %.4f%%\n",
                length, longer.count, wrong, 100 * longer.median, 100 * longer.p95, 100 * longer.max);
    EXPECT_EQ(wrong, 0u);
    if (length == 5) EXPECT_LT(longer.max, 0.001);
  }
}

TEST(TwoViewTools, OutputsIdenticalForAnyThreadCount) {
  const SceneDir s = MakeSceneDir(4, 400);
  const std::string& d = s.dir;
  for (int threads : {1, 2}) {
    const std::string t = std::to_string(threads);
    ASSERT_EQ(RunCommand(ToolPath("essential") + " -q --matches " + d + "/matches.txt --cameras " + d +
                         "/cameras.txt --out " + d + "/g" + t + ".bin --seed 3 --threads " + t).exit_code, 0);
    ASSERT_EQ(RunCommand(ToolPath("triangulate") + " -q --model " + d + "/poses_only --matches " + d +
                         "/matches.txt --out " + d + "/tri" + t + " --threads " + t).exit_code, 0);
    ASSERT_EQ(RunCommand(ToolPath("pnp") + " -q --correspondences " + d + "/correspondences.txt --cameras " + d +
                         "/cameras.txt --out " + d + "/p" + t + ".txt --threads " + t).exit_code, 0);
  }
  EXPECT_TRUE(test::ReadFile(d + "/g1.bin") == test::ReadFile(d + "/g2.bin"));
  // Text files differ only in their first line (the command line).
  const auto body = [](const std::string& text) { return text.substr(text.find('\n')); };
  EXPECT_TRUE(body(test::ReadFile(d + "/tri1/points3D.txt")) == body(test::ReadFile(d + "/tri2/points3D.txt")));
  EXPECT_TRUE(body(test::ReadFile(d + "/p1.txt")) == body(test::ReadFile(d + "/p2.txt")));
  EXPECT_GT(test::ReadFile(d + "/tri1/points3D.txt").size(), 10000u);
}

// Like COLMAP's point_triangulator, mvg-triangulate keeps the model's points
// (ids and positions) and continues their tracks; --clear-points starts over.
TEST(TwoViewTools, TriangulateKeepsAndContinuesExistingPoints) {
  const SceneDir s = MakeSceneDir(4, 400);
  const std::string& d = s.dir;
  ASSERT_EQ(RunCommand(ToolPath("triangulate") + " -q --model " + d + "/poses_only --matches " + d +
                       "/matches.txt --out " + d + "/full").exit_code, 0);
  Reconstruction full;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(d + "/full", &full, &error)) << error;
  // Unlink the last image's observations from every point (points keep >= 2).
  Reconstruction partial = full;
  const image_t last = partial.images.rbegin()->first;
  size_t removed = 0;
  for (auto& [id, point] : partial.points3D) {
    if (point.track.size() < 3) continue;
    auto& track = point.track;
    const auto it = std::find_if(track.begin(), track.end(), [&](const TrackElement& e) { return e.image_id == last; });
    if (it == track.end()) continue;
    partial.images.at(last).points2D.at(it->point2D_idx).point3D_id = kInvalidPoint3DId;
    track.erase(it);
    ++removed;
  }
  ASSERT_GT(removed, 50u);
  ASSERT_EQ(partial.Validate(), "");
  RunCommand("mkdir -p " + d + "/partial");
  ASSERT_TRUE(WriteColmapModel(partial, d + "/partial", ModelFormat::kText, &error)) << error;
  auto r = RunCommand(ToolPath("triangulate") + " --model " + d + "/partial --matches " + d + "/matches.txt --out " +
                      d + "/continued");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("kept " + std::to_string(partial.points3D.size()) + " points3D"), std::string::npos) << r.err;
  Reconstruction continued;
  ASSERT_TRUE(ReadColmapModel(d + "/continued", &continued, &error)) << error;
  EXPECT_EQ(continued.Validate(), "");
  size_t restored = 0;
  for (const auto& [id, point] : partial.points3D) {
    ASSERT_TRUE(continued.points3D.count(id)) << id;
    const Point3D& now = continued.points3D.at(id);
    EXPECT_EQ(now.xyz, point.xyz);
    EXPECT_GE(now.track.size(), point.track.size());
    restored += now.track.size() - point.track.size();
  }
  EXPECT_GE(restored, removed * 95 / 100);
  EXPECT_LE(restored, removed);
  // --clear-points: the same as triangulating from scratch.
  ASSERT_EQ(RunCommand(ToolPath("triangulate") + " -q --clear-points --model " + d + "/partial --matches " + d +
                       "/matches.txt --out " + d + "/cleared").exit_code, 0);
  const auto body = [](const std::string& text) { return text.substr(text.find('\n')); };
  EXPECT_TRUE(body(test::ReadFile(d + "/cleared/points3D.txt")) == body(test::ReadFile(d + "/full/points3D.txt")));
}

TEST(TwoViewTools, HelpBadInputAndNoSolution) {
  for (const std::string tool : {"essential", "pnp", "triangulate"}) {
    const auto help = RunCommand(ToolPath(tool) + " --help");
    EXPECT_EQ(help.exit_code, 0);
    EXPECT_NE(help.out.find("Examples:"), std::string::npos) << tool;
    EXPECT_NE(help.out.find("--threads"), std::string::npos) << tool;
    EXPECT_EQ(RunCommand(ToolPath(tool) + " --bogus").exit_code, 2) << tool;
  }
  const std::string d = test::MakeTempDir();
  auto r = RunCommand(ToolPath("essential") + " --matches " + d + "/missing.txt --out " + d + "/g.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("error: matches file does not exist or is not a file: " + d + "/missing.txt"),
            std::string::npos) << r.err;
  r = RunCommand(ToolPath("essential") + " --matches " + d + "/missing.txt --out " + d + "/g.txt --method 9pt");
  EXPECT_EQ(r.exit_code, 2);
  // Options checked by their struct's Check(), reported under the flag as
  // usage errors (exit 2); a malformed --image-size is bad input (exit 1).
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"essential --min-inliers 5", "error: --min-inliers: min_num_inliers must be >= 8"},
           {"essential --confidence 1", "error: --confidence: confidence must be in (0, 1)"},
           {"pnp --model " + d + " --max-error-px 0", "error: --max-error-px: max_error_px must be > 0"},
           {"triangulate --model " + d + " --max-error-px -1", "error: --max-error-px: max_reprojection_error_px must be > 0"},
           {"triangulate --model " + d + " --min-tri-angle-deg 180", "error: --min-tri-angle-deg: min_tri_angle_deg"},
           {"essential --image-size 640,480 --camera-model PINHOLE --camera-params 1,1,1,1", "error: --image-size must be WxH"}}) {
    r = RunCommand(ToolPath("") + args + " --matches " + d + "/missing.txt --out " + d + "/g.txt");
    EXPECT_EQ(r.exit_code, args.find("--image-size") == std::string::npos ? 2 : 1) << args;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << "\n" << r.err;
  }
  // A malformed matches file: FILE:LINE.
  test::WriteFile(d + "/bad.txt", "IMAGE 1 1 a.png 1 0 0\n1 x\n");
  r = RunCommand(ToolPath("essential") + " --matches " + d + "/bad.txt --out " + d + "/g.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(d + "/bad.txt:2: keypoint y is not a number: 'x'"), std::string::npos) << r.err;
  EXPECT_FALSE(test::ReadFile(d + "/g.txt").size() > 0);
  // 5pt without cameras: a usage error with a hint.
  auto rng = test::TestRng();
  FeatureMatches features;
  for (image_t id : {1u, 2u}) {
    ImageKeypoints& image = features.images[id];
    image.image_id = id;
    image.camera_id = 1;
    image.name = "n" + std::to_string(id);
    for (int k = 0; k < 50; ++k) image.keypoints.push_back({test::UniformVector2(rng, {0, 0}, {640, 480}), 0, 0});
  }
  ImagePairMatches pair{1, 2, {}};
  for (uint32_t k = 0; k < 50; ++k) pair.matches.push_back({k, k});  // Independent random points.
  features.pairs.push_back(pair);
  std::string error;
  ASSERT_TRUE(WriteFeatureMatches(features, d + "/noise.txt", &error)) << error;
  r = RunCommand(ToolPath("essential") + " --matches " + d + "/noise.txt --out " + d + "/g.txt --method 5pt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("hint:"), std::string::npos) << r.err;
  // Pure noise: an explicit "no solution", a DEGENERATE record.
  r = RunCommand(ToolPath("essential") + " --matches " + d + "/noise.txt --camera-model SIMPLE_PINHOLE "
                 "--camera-params 500,320,240 --out " + d + "/g.txt");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("pair (1, 2): no solution"), std::string::npos) << r.err;
  std::vector<TwoViewGeometry> geometries;
  ASSERT_TRUE(ReadTwoViewGeometries(d + "/g.txt", &geometries, &error)) << error;
  ASSERT_EQ(geometries.size(), 1u);
  EXPECT_EQ(geometries[0].config, TwoViewConfig::kDegenerate);
  EXPECT_EQ(test::ReadFile(d + "/g.txt").rfind("# mvg-essential ", 0), 0u);
  // PnP with too few correspondences: no_solution.
  std::vector<ImageCorrespondences> corr(1);
  corr[0].image_id = 1;
  corr[0].camera_id = 1;
  corr[0].name = "a.png";
  for (int k = 0; k < 4; ++k) corr[0].correspondences.push_back({Eigen::Vector2d(k, 2 * k), Eigen::Vector3d(k, 1, 5), -1});
  ASSERT_TRUE(WriteCorrespondences(corr, d + "/c.txt", &error));
  test::WriteFile(d + "/cameras.txt", "1 SIMPLE_PINHOLE 640 480 500 320 240\n");
  r = RunCommand(ToolPath("pnp") + " --correspondences " + d + "/c.txt --cameras " + d + "/cameras.txt --out " + d +
                 "/p.txt");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("image a.png: no solution"), std::string::npos) << r.err;
  EXPECT_NE(test::ReadFile(d + "/p.txt").find("POSE 1 1 a.png no_solution 0 4"), std::string::npos);
  // Missing camera: error naming the image.
  test::WriteFile(d + "/cameras2.txt", "7 SIMPLE_PINHOLE 640 480 500 320 240\n");
  r = RunCommand(ToolPath("pnp") + " --correspondences " + d + "/c.txt --cameras " + d + "/cameras2.txt --out " + d +
                 "/p.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("image a.png (id 1) has camera 1 which is not in the cameras"), std::string::npos) << r.err;
  // Triangulate with no image of the matches in the model.
  RunCommand("mkdir -p " + d + "/empty_model && touch " + d + "/empty_model/cameras.txt " + d +
             "/empty_model/images.txt " + d + "/empty_model/points3D.txt");
  r = RunCommand(ToolPath("triangulate") + " --model " + d + "/empty_model --matches " + d + "/noise.txt --out " + d +
                 "/tri");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no image of the matches file is in the model"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace mvg
