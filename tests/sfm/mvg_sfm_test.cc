// mvg-sfm end to end on files: a rendered scene's noisy true matches and
// their verified geometries in, COLMAP models out; the JSON log; identical
// models for any --threads; bad input exits 1 without a model.
#include <gtest/gtest.h>

#include <map>

#include <nlohmann/json.hpp>

#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "tests/sfm/sfm_scenes.h"
#include "tests/small_run.h"

namespace mvg {
namespace {

struct SceneFiles {
  std::string dir, matches, geometries, cameras;
  Reconstruction truth;
};

const SceneFiles& Files() {
  static SceneFiles files;
  if (!files.dir.empty()) return files;
  files.truth = test::RenderedTruth("tool12", "--views 12 --image-size 640x480 --seed 11 --points-per-view 300");
  const auto scene = test::CachedNoisyVerifiedMatches("tool12", files.truth, 0.5, 0.2, true, 12);
  const char* base = std::getenv("TMPDIR");
  files.dir = std::string(base ? base : "/tmp") + "/mvg_sfm_tool_test." + std::to_string(getpid());
  test::RunCommand("rm -rf '" + files.dir + "' && mkdir -p '" + files.dir + "'");
  files.matches = files.dir + "/matches.bin";
  files.geometries = files.dir + "/geometries.bin";
  files.cameras = files.dir + "/cameras.txt";
  std::string error;
  EXPECT_TRUE(WriteFeatureMatches(scene.features, files.matches, &error)) << error;
  EXPECT_TRUE(WriteTwoViewGeometries(scene.geometries, files.geometries, &error)) << error;
  EXPECT_TRUE(WriteColmapCamerasText(files.truth.cameras, files.cameras, &error)) << error;
  return files;
}

test::CommandResult Sfm(const std::string& args) { return test::RunCommand(test::ToolPath("sfm") + " " + args); }

TEST(MvgSfm, WritesModelAndLog) {
  const SceneFiles& f = Files();
  const std::string out = test::MakeTempDir() + "/sparse";
  const auto r = Sfm("--matches " + f.matches + " --geometries " + f.geometries + " --cameras " + f.cameras +
                     " --out " + out + " --format txt --log " + out + ".json --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("registered"), std::string::npos) << r.err;
  Reconstruction model;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(out + "/0", &model, &error)) << error;
  EXPECT_EQ(model.images.size(), f.truth.images.size());
  EXPECT_FALSE(test::RunCommand("test -e " + out + "/1").exit_code == 0);
  const ModelComparison c = test::CompareWithTruth(model, f.truth);
  EXPECT_LT(c.median_rotation_error_deg, 0.05);
  const nlohmann::json log = nlohmann::json::parse(test::ReadFile(out + ".json"));
  EXPECT_EQ(log["models"].size(), 1u);
  EXPECT_EQ(log["models"][0]["num_images"], f.truth.images.size());
  EXPECT_EQ(log["threads"], 2);
  EXPECT_TRUE(log["timings_s"].contains("mapping_total"));
  ASSERT_FALSE(log["events"].empty());
  EXPECT_EQ(log["events"][0]["event"], "initial_pair");
  EXPECT_EQ(log["events"].back()["event"], "model_closed");
}

// The focal length unknown: cameras made from --image-size (1.2 x 640).
TEST(MvgSfm, FocalUnknownFromImageSize) {
  const SceneFiles& f = Files();
  const std::string out = test::MakeTempDir() + "/sparse";
  const auto r = Sfm("--matches " + f.matches + " --image-size 640x480 --camera-model SIMPLE_RADIAL --out " + out +
                     " -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  Reconstruction model;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(out + "/0", &model, &error)) << error;
  EXPECT_EQ(model.images.size(), f.truth.images.size());
  EXPECT_NEAR(model.cameras.begin()->second.params[0], f.truth.cameras.begin()->second.params[0], 10.0);
}

TEST(MvgSfm, IdenticalModelsForAnyThreadCount) {
  const SceneFiles& f = Files();
  const std::string dir = test::MakeTempDir();
  for (const char* threads : {"1", "3"}) {
    const auto r = Sfm("--matches " + f.matches + " --geometries " + f.geometries + " --cameras " + f.cameras +
                       " --out " + dir + "/t" + threads + " --seed 4 -q --threads " + threads);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  for (const char* file : {"cameras.bin", "images.bin", "points3D.bin"}) {
    const std::string a = test::ReadFile(dir + "/t1/0/" + file), b = test::ReadFile(dir + "/t3/0/" + file);
    EXPECT_FALSE(a.empty());
    EXPECT_TRUE(a == b) << file << " differs between --threads 1 and 3";
  }
}

void ExpectFailureWithoutModel(const test::CommandResult& r, const std::string& out, const std::string& message) {
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("error: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  EXPECT_NE(test::RunCommand("test -e " + out + "/0").exit_code, 0) << "a model was written";
}

TEST(MvgSfm, OneImageFails) {
  const SceneFiles& f = Files();
  FeatureMatches one;
  std::string error;
  ASSERT_TRUE(ReadFeatureMatches(f.matches, &one, &error)) << error;
  while (one.images.size() > 1) one.images.erase(std::prev(one.images.end()));
  one.pairs.clear();
  const std::string dir = test::MakeTempDir();
  ASSERT_TRUE(WriteFeatureMatches(one, dir + "/one.txt", &error)) << error;
  test::WriteFile(dir + "/none.txt", "# no geometries\n");
  const auto r = Sfm("--matches " + dir + "/one.txt --geometries " + dir + "/none.txt --cameras " + f.cameras +
                     " --out " + dir + "/out");
  ExpectFailureWithoutModel(r, dir + "/out", "at least two images");
}

// Unrelated images: random matches only, verified here (no --geometries).
TEST(MvgSfm, UnrelatedImagesFail) {
  const SceneFiles& f = Files();
  FeatureMatches random;
  std::string error;
  ASSERT_TRUE(ReadFeatureMatches(f.matches, &random, &error)) << error;
  if (test::SmallRun()) {
    // Under MVG_TEST_SMALL the first 4 images and the pairs among them, not
    // all 12 and their pairs: a pair of random matches verifies nothing, so
    // each of its RANSACs runs to the trials that would find a model of
    // min_num_inliers (about 20000 a pair in all), minutes under ASan.
    while (random.images.size() > 4) random.images.erase(std::prev(random.images.end()));
    random.pairs.erase(std::remove_if(random.pairs.begin(), random.pairs.end(),
                                      [&](const ImagePairMatches& pair) {
                                        return !random.images.count(pair.image_id1) ||
                                               !random.images.count(pair.image_id2);
                                      }),
                       random.pairs.end());
    ASSERT_FALSE(random.pairs.empty());
  }
  std::mt19937_64 rng(5);
  for (ImagePairMatches& pair : random.pairs) {
    const size_t n1 = random.images.at(pair.image_id1).keypoints.size();
    const size_t n2 = random.images.at(pair.image_id2).keypoints.size();
    for (FeatureMatch& m : pair.matches) m = {static_cast<uint32_t>(rng() % n1), static_cast<uint32_t>(rng() % n2)};
  }
  const std::string dir = test::MakeTempDir();
  ASSERT_TRUE(WriteFeatureMatches(random, dir + "/random.bin", &error)) << error;
  const auto r = Sfm("--matches " + dir + "/random.bin --cameras " + f.cameras + " --out " + dir + "/out -q");
  ExpectFailureWithoutModel(r, dir + "/out", "pair");
}

// Every geometry DEGENERATE: nothing to start from, and an existing earlier
// result is left alone.
TEST(MvgSfm, AllDegenerateFailsAndKeepsEarlierOutput) {
  const SceneFiles& f = Files();
  std::vector<TwoViewGeometry> geometries;
  std::string error;
  ASSERT_TRUE(ReadTwoViewGeometries(f.geometries, &geometries, &error)) << error;
  for (TwoViewGeometry& g : geometries) {
    g.config = TwoViewConfig::kDegenerate;
    g.inlier_matches.clear();
  }
  const std::string dir = test::MakeTempDir();
  ASSERT_TRUE(WriteTwoViewGeometries(geometries, dir + "/degenerate.txt", &error)) << error;
  const auto r = Sfm("--matches " + f.matches + " --geometries " + dir + "/degenerate.txt --cameras " + f.cameras +
                     " --out " + dir + "/out");
  ExpectFailureWithoutModel(r, dir + "/out", "degenerate");
  // No temporary folder is left either.
  EXPECT_EQ(test::RunCommand("ls -A " + dir + "/out 2>/dev/null").out, "");
}

// The whole chain: rendered images in, extraction and matching with
// mvg-match's defaults inside mvg-sfm, a model out: the 12-view orbit of
// Regress.MvgAgainstColmap (30 degrees between views: few tracks reach a third
// view, 6 to 21 points3D for some new images), once with the true camera,
// once with the focal length unknown (no EXIF: 1.2 x 640 to start). At
// 320x240 the registration from a pair is what keeps one model: PnP alone
// (COLMAP's way, --no-pair-registration) splits that orbit.
TEST(MvgSfm, ImagesToModel) {
  const std::string dir = test::MakeTempDir();
  const auto render = test::RunCommand(test::ToolPath("render") +
                                       " --trajectory orbit --views 12 --image-size 640x480 --seed 22 --threads 2 -q"
                                       " --out " + dir + "/scene");
  ASSERT_EQ(render.exit_code, 0) << render.err;
  Reconstruction truth;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(dir + "/scene/gt", &truth, &error)) << error;
  for (const std::string& cameras : {" --cameras " + dir + "/scene/gt/cameras.txt", std::string(" --camera-model SIMPLE_RADIAL")}) {
    const auto r = Sfm("--images " + dir + "/scene/images" + cameras + " --out " + dir + "/sparse --threads 2 -q");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    Reconstruction model;
    ASSERT_TRUE(ReadColmapModel(dir + "/sparse/0", &model, &error)) << error;
    EXPECT_EQ(model.images.size(), truth.images.size()) << cameras;
    EXPECT_NE(test::RunCommand("test -d " + dir + "/sparse/1").exit_code, 0) << cameras << ": more than one model";
    const ModelComparison c = test::CompareWithTruth(model, truth);
    EXPECT_LT(c.median_rotation_error_deg, 0.05) << cameras;
    EXPECT_LT(c.median_center_error_relative, 0.001) << cameras;
    std::printf("images -> model (%s): %zu/%zu registered, median rotation %.4f deg, centre %.5f of extent\n",
                cameras.c_str(), c.num_common_images, truth.images.size(), c.median_rotation_error_deg,
                c.median_center_error_relative);
  }
  // With COLMAP's keypoint choice PnP alone registers this 640x480 orbit too;
  // at 320x240 its views share too few points3D for PnP (4 + 3 + 3 views in
  // three models), and registration from a verified pair keeps one model.
  const auto small = test::RunCommand(test::ToolPath("render") +
                                      " --trajectory orbit --views 12 --image-size 320x240 --seed 22 --threads 2 -q"
                                      " --out " + dir + "/small");
  ASSERT_EQ(small.exit_code, 0) << small.err;
  std::map<std::string, size_t> registered;
  for (const std::string& how : {"", " --no-pair-registration"}) {
    const std::string out = dir + "/small_sparse" + (how.empty() ? "" : "_pnp_only");
    const auto r = Sfm("--images " + dir + "/small/images --camera-model SIMPLE_RADIAL --out " + out +
                       " --threads 2 -q" + how);
    ASSERT_EQ(r.exit_code, 0) << how << r.err;
    Reconstruction largest;
    ASSERT_TRUE(ReadColmapModel(out + "/0", &largest, &error)) << error;
    registered[how] = largest.images.size();
  }
  EXPECT_EQ(registered[""], truth.images.size());
  EXPECT_LT(registered[" --no-pair-registration"], truth.images.size())
      << "PnP alone registered every view at 320x240: the test no longer shows what registration from a pair adds";
}

TEST(MvgSfm, BadUsage) {
  EXPECT_EQ(Sfm("--out /tmp/x --format png").exit_code, 2);
  const auto r = Sfm("--out " + test::MakeTempDir() + "/out");
  EXPECT_EQ(r.exit_code, 2);  // nothing to map: a usage error
  EXPECT_NE(r.err.find("--colmap-db"), std::string::npos) << r.err;
  const auto missing = Sfm("--matches /nonexistent/m.bin --out " + test::MakeTempDir() + "/out");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("/nonexistent/m.bin"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace mvg
