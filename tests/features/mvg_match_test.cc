// mvg-match end to end: a rendered scene matched, verified, scored against
// the truth and exported to COLMAP; bad input; COLMAP import and export.
#include <gtest/gtest.h>

#include <fstream>

#include "lib/eval/match_scoring.h"
#include "lib/io/colmap_database.h"
#include "lib/io/features.h"
#include "tests/eval/rendered_scene.h"
#include "tests/small_run.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

std::string Match() { return test::ToolPath("match"); }

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

// Verified matches on a rendered scene with known cameras are >= 99%
// correct, and the outputs are byte-identical for 1 and 2 threads. Under
// MVG_TEST_SMALL 4 views (6 pairs) instead of 6 (15), with the same bars.
TEST(MvgMatch, VerifiedMatchesAreCorrectAndDeterministic) {
  const size_t views = test::SmallOr(6, 4);
  const std::string scene = test::RenderedScene("forward", static_cast<int>(views), "640x480");
  const std::string dir = test::MakeTempDir();
  std::string outputs[2];
  for (int threads : {1, 2}) {
    const std::string tag = std::to_string(threads);
    const test::CommandResult r = test::RunCommand(Match() + " --images " + scene + "/images --cameras " + scene +
                                       "/gt/cameras.txt --verify --geometries " + dir + "/g" + tag +
                                       ".bin --out " + dir + "/m" + tag + ".bin --threads " + tag);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    outputs[threads - 1] = test::ReadFile(dir + "/m" + tag + ".bin") + test::ReadFile(dir + "/g" + tag + ".bin");
  }
  EXPECT_EQ(outputs[0], outputs[1]);

  FeatureMatches features;
  std::vector<TwoViewGeometry> geometries;
  std::string error;
  ASSERT_TRUE(ReadFeatureMatches(dir + "/m1.bin", &features, &error)) << error;
  ASSERT_TRUE(ReadTwoViewGeometries(dir + "/g1.bin", &geometries, &error)) << error;
  EXPECT_EQ(features.images.size(), views);
  EXPECT_EQ(features.pairs.size(), views * (views - 1) / 2);
  ASSERT_EQ(geometries.size(), views * (views - 1) / 2);
  FeatureMatches verified = features;
  for (size_t p = 0; p < geometries.size(); ++p) verified.pairs[p].matches = geometries[p].inlier_matches;
  RigTruth truth;
  ASSERT_TRUE(ReadRigTruth(scene, {}, &truth, &error)) << error;
  MatchScore score;
  ASSERT_TRUE(ScoreMatches(verified, truth, MatchScoringOptions(), 2, &score, &error)) << error;
  EXPECT_GT(score.num_matches, 2000u);
  EXPECT_GE(score.Precision(), 0.99) << score.num_correct << " of " << score.num_matches;
}

// True repetition (builtin:facade: 80 identical windows): verified matches
// stay >= 99% correct, because the pairs matched across different walls'
// windows contradict the known cameras and are rejected; without the rules
// they are kept.
TEST(MvgMatch, RepeatedStructureStaysAbove99Percent) {
  const std::string dir = test::MakeTempDir();
  const std::string scene = dir + "/facade";
  const test::CommandResult render = test::RunCommand(
      test::ToolPath("render") + " --scene builtin:facade --trajectory orbit --views 8 --image-size 640x480 --seed 5 "
      "--supersample 1 --quiet --out " + scene);
  ASSERT_EQ(render.exit_code, 0) << render.err;
  RigTruth truth;
  std::string error;
  ASSERT_TRUE(ReadRigTruth(scene, {}, &truth, &error)) << error;
  MatchScore scores[2];
  for (int rules = 0; rules < 2; ++rules) {
    const std::string tag = std::to_string(rules);
    const test::CommandResult r = test::RunCommand(
        Match() + " --images " + scene + "/images --cameras " + scene + "/gt/cameras.txt --verify --geometries " +
        dir + "/g" + tag + ".bin --out " + dir + "/m" + tag + ".bin -q" + (rules ? "" : " --no-consistency"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    FeatureMatches features;
    std::vector<TwoViewGeometry> geometries;
    ASSERT_TRUE(ReadFeatureMatches(dir + "/m" + tag + ".bin", &features, &error)) << error;
    ASSERT_TRUE(ReadTwoViewGeometries(dir + "/g" + tag + ".bin", &geometries, &error)) << error;
    for (size_t p = 0; p < geometries.size(); ++p) features.pairs[p].matches = geometries[p].inlier_matches;
    ASSERT_TRUE(ScoreMatches(features, truth, MatchScoringOptions(), 2, &scores[rules], &error)) << error;
  }
  EXPECT_GT(scores[1].num_matches, 3000u);
  EXPECT_GE(scores[1].Precision(), 0.99) << scores[1].num_correct << " of " << scores[1].num_matches;
  EXPECT_LT(scores[0].Precision(), scores[1].Precision());
}

// The exported database: colmap mapper registers every view.
TEST(MvgMatch, ColmapMapperRegistersEveryView) {
  if (!test::HaveColmap()) GTEST_SKIP() << "colmap not installed";
  const std::string scene = test::RenderedScene("forward", 6, "320x240");
  const std::string dir = test::MakeTempDir();
  const test::CommandResult r = test::RunCommand(Match() + " --images " + scene + "/images --verify --geometries " + dir +
                                     "/g.bin --out " + dir + "/m.bin --colmap-db " + dir + "/database.db -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const test::CommandResult mapper =
      test::RunCommand("mkdir -p " + dir + "/sparse && colmap mapper --database_path " + dir + "/database.db --image_path " +
                 scene + "/images --output_path " + dir + "/sparse --Mapper.num_threads 2 > " + dir + "/mapper.log 2>&1");
  ASSERT_EQ(mapper.exit_code, 0) << test::ReadFile(dir + "/mapper.log");
  const test::CommandResult analyzer = test::RunCommand("colmap model_analyzer --path " + dir + "/sparse/0 2>&1");
  ASSERT_EQ(analyzer.exit_code, 0) << analyzer.out;
  EXPECT_NE(analyzer.out.find("Registered images: 6"), std::string::npos) << analyzer.out;
}

// COLMAP's own database read, written back by us and read again keeps every
// keypoint, match and geometry; our files carry the same.
TEST(MvgMatch, ColmapImportExportKeepsEverything) {
  if (!test::HaveColmap()) GTEST_SKIP() << "colmap not installed";
  const std::string scene = test::RenderedScene("forward", 6, "320x240");
  const std::string dir = test::MakeTempDir();
  const std::string db = dir + "/colmap.db";
  const test::CommandResult colmap = test::RunCommand(
      "colmap feature_extractor --database_path " + db + " --image_path " + scene +
      "/images --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads 2 > " + dir + "/log 2>&1 && "
      "colmap exhaustive_matcher --database_path " + db + " --SiftMatching.use_gpu 0 --SiftMatching.num_threads 2 >> " +
      dir + "/log 2>&1");
  ASSERT_EQ(colmap.exit_code, 0) << test::ReadFile(dir + "/log");
  const test::CommandResult r = test::RunCommand(Match() + " --from-colmap-db " + db + " --out " + dir + "/m.bin --geometries " +
                                     dir + "/g.bin --out-cameras " + dir + "/cameras.txt --colmap-db " + dir +
                                     "/again.db");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ColmapDatabase original, again;
  std::string error;
  ASSERT_TRUE(ReadColmapDatabase(db, &original, &error)) << error;
  ASSERT_TRUE(ReadColmapDatabase(dir + "/again.db", &again, &error)) << error;
  FeatureMatches ours;
  std::vector<TwoViewGeometry> geometries;
  ASSERT_TRUE(ReadFeatureMatches(dir + "/m.bin", &ours, &error)) << error;
  ASSERT_TRUE(ReadTwoViewGeometries(dir + "/g.bin", &geometries, &error)) << error;
  ASSERT_EQ(original.features.images.size(), 6u);
  ASSERT_GT(original.features.pairs.size(), 5u);
  ASSERT_EQ(again.cameras.size(), original.cameras.size());
  for (const FeatureMatches* other : {&again.features, &ours}) {
    ASSERT_EQ(other->images.size(), original.features.images.size());
    for (const auto& [id, image] : original.features.images) {
      const ImageKeypoints& copy = other->images.at(id);
      EXPECT_EQ(copy.name, image.name);
      EXPECT_EQ(copy.descriptors, image.descriptors);
      ASSERT_EQ(copy.keypoints.size(), image.keypoints.size());
      for (size_t k = 0; k < image.keypoints.size(); ++k) {
        // Positions are float32 in the database either way; scale and
        // orientation come from COLMAP's 6-column affine shapes and are
        // stored back as float32 (4 columns).
        EXPECT_EQ(copy.keypoints[k].xy, image.keypoints[k].xy);
        EXPECT_FLOAT_EQ(copy.keypoints[k].scale, image.keypoints[k].scale);
        EXPECT_NEAR(copy.keypoints[k].orientation, image.keypoints[k].orientation, 1e-6);
      }
    }
    ASSERT_EQ(other->pairs.size(), original.features.pairs.size());
    for (size_t p = 0; p < original.features.pairs.size(); ++p) {
      EXPECT_EQ(other->pairs[p].matches, original.features.pairs[p].matches);
    }
  }
  for (const std::vector<TwoViewGeometry>* other : {&again.geometries, &geometries}) {
    ASSERT_EQ(other->size(), original.geometries.size());
    for (size_t p = 0; p < original.geometries.size(); ++p) {
      EXPECT_EQ((*other)[p].config, original.geometries[p].config);
      EXPECT_EQ((*other)[p].inlier_matches, original.geometries[p].inlier_matches);
      EXPECT_EQ((*other)[p].F, original.geometries[p].F);
    }
  }
}

// Bad input: a clear error naming the culprit, exit 1 (2 for usage), and no
// output file.
// The verification threshold follows the cameras: 1 px with --cameras
// (distortion known), COLMAP's 4 px for the guessed cameras, whose
// unmodelled distortion moves correct matches pixels off their epipolar
// lines (docs/match.md); --max-error-px overrides both.
TEST(MvgMatch, VerificationThresholdFollowsTheCameras) {
  const std::string scene = test::RenderedScene("forward", 6, "320x240");
  const std::string dir = test::MakeTempDir();
  const std::string keypoints = dir + "/keypoints.bin";
  ASSERT_EQ(test::RunCommand(Match() + " --images " + scene + "/images --mode none -q --out " + keypoints).exit_code, 0);
  auto geometries = [&](const std::string& tag, const std::string& args) {
    const test::CommandResult r = test::RunCommand(Match() + " --features " + keypoints + " --verify -q --out " + dir +
                                                   "/m" + tag + ".bin --geometries " + dir + "/g" + tag + ".bin " + args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return test::ReadFile(dir + "/g" + tag + ".bin");
  };
  const std::string cameras = "--cameras " + scene + "/gt/cameras.txt";
  const std::string guessed = geometries("guessed", ""), guessed4 = geometries("guessed4", "--max-error-px 4"),
                    guessed1 = geometries("guessed1", "--max-error-px 1");
  EXPECT_EQ(guessed, guessed4);
  EXPECT_NE(guessed, guessed1);
  const std::string known = geometries("known", cameras), known1 = geometries("known1", cameras + " --max-error-px 1"),
                    known4 = geometries("known4", cameras + " --max-error-px 4");
  EXPECT_EQ(known, known1);
  EXPECT_NE(known, known4);
}

TEST(MvgMatch, BadInput) {
  const std::string scene = test::RenderedScene("forward", 6, "320x240");
  const std::string dir = test::MakeTempDir();
  const std::string out = dir + "/out.bin";
  auto run = [&](const std::string& args) { return test::RunCommand(Match() + " " + args + " --out " + out); };
  auto expect_error = [&](const test::CommandResult& r, int code, const std::string& message) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    EXPECT_FALSE(Exists(out));
  };
  test::RunCommand("mkdir -p " + dir + "/empty");
  test::WriteFile(dir + "/empty/readme.txt", "no images here");
  expect_error(run("--images " + dir + "/empty"), 1, "error: no images in " + dir + "/empty");
  expect_error(run("--images " + dir + "/missing"), 1, "missing");
  // Pairs naming an unknown image: FILE:LINE.
  test::WriteFile(dir + "/pairs.txt", "000001.png 000002.png\n000001.png nope.png\n");
  expect_error(run("--images " + scene + "/images --mode pairs --pairs " + dir + "/pairs.txt"), 1,
               dir + "/pairs.txt:2: unknown image 'nope.png'");
  // Out-of-range options.
  expect_error(run("--images " + scene + "/images --max-ratio 1.5"), 2, "--max-ratio");  // Check(): usage.
  expect_error(run("--images " + scene + "/images --max-features 0"), 2, "--max-features");
  expect_error(run("--images " + scene + "/images --overlap 0 --mode sequential"), 2, "--overlap");
  expect_error(run("--images " + scene + "/images --mode nonsense"), 2, "--mode");
  expect_error(run("--images " + scene + "/images --verify"), 2, "--geometries");
  // A truncated features file.
  const std::string keypoints = dir + "/keypoints.bin";
  ASSERT_EQ(test::RunCommand(Match() + " --images " + scene + "/images --mode none -q --out " + keypoints).exit_code, 0);
  std::string bytes = test::ReadFile(keypoints);
  test::WriteFile(dir + "/truncated.bin", bytes.substr(0, bytes.size() / 2));
  expect_error(run("--features " + dir + "/truncated.bin"), 1, "truncated.bin");
  // The keypoints file matched later equals one run from the images.
  ASSERT_EQ(run("--features " + keypoints + " -q").exit_code, 0);
  const std::string from_file = test::ReadFile(out);
  ASSERT_EQ(test::RunCommand(Match() + " --images " + scene + "/images -q --out " + dir + "/direct.bin").exit_code, 0);
  EXPECT_EQ(from_file, test::ReadFile(dir + "/direct.bin"));
  test::RunCommand("rm -f " + out);
  // A corrupt image among good ones: named, skipped, the rest matched.
  test::RunCommand("mkdir -p " + dir + "/mixed && cp " + scene + "/images/00000[1-3].png " + dir + "/mixed/");
  test::WriteFile(dir + "/mixed/000009.png", "garbage");
  const test::CommandResult mixed = run("--images " + dir + "/mixed");
  EXPECT_EQ(mixed.exit_code, 0) << mixed.err;
  EXPECT_NE(mixed.err.find("skipped " + dir + "/mixed/000009.png"), std::string::npos) << mixed.err;
  EXPECT_NE(mixed.err.find("1 skipped: 000009.png"), std::string::npos) << mixed.err;
  FeatureMatches features;
  std::string error;
  ASSERT_TRUE(ReadFeatureMatches(out, &features, &error)) << error;
  EXPECT_EQ(features.images.size(), 3u);
  EXPECT_EQ(features.pairs.size(), 3u);
}

}  // namespace
}  // namespace mvg
