// mvg-match's pair lists, shards and merge end to end: a job split into 3
// shards and merged equals the single run byte for byte (exhaustive and
// retrieval, verified with known cameras and the consistency rules); bad
// pair lists, shard options and merges are clear errors with no output.
#include <gtest/gtest.h>

#include <fstream>

#include "lib/features/pair_selection.h"
#include "lib/io/features.h"
#include "tests/eval/rendered_scene.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

std::string Match() { return test::ToolPath("match"); }

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

test::CommandResult RunMatch(const std::string& args) { return test::RunCommand(Match() + " " + args); }

// Keypoints of a small rendered random trajectory, extracted once per process.
const std::string& Keypoints() {
  static const std::string path = [] {
    const std::string scene = test::RenderedScene("random", 12, "320x240");
    const std::string file = scene + "/keypoints.bin";
    const test::CommandResult r = RunMatch("--images " + scene + "/images --mode none --out " + file + " -q");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return file;
  }();
  return path;
}

std::string Cameras() { return test::RenderedScene("random", 12, "320x240") + "/gt/cameras.txt"; }

void ExpectShardsMergeToSingleRun(const std::string& mode) {
  const std::string dir = test::MakeTempDir();
  const std::string common = "--features " + Keypoints() + " --cameras " + Cameras() + " -q ";
  test::CommandResult r = RunMatch(common + mode + " --verify --out " + dir + "/single.txt --geometries " + dir +
                              "/single_g.txt --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunMatch(common + mode + " --out-pairs " + dir + "/pairs.txt --shards 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(Exists(dir + "/single.bin"));

  // The shard lists are consecutive, balanced, and together the whole list.
  std::map<std::string, image_t> ids;
  FeatureMatches single;
  std::string error;
  ASSERT_TRUE(ReadFeatureMatches(dir + "/single.txt", &single, &error)) << error;
  for (const auto& [id, image] : single.images) ids[image.name] = id;
  ImagePairs all, joined;
  ASSERT_TRUE(ReadImagePairs(dir + "/pairs.txt", ids, &all, &error)) << error;
  ASSERT_EQ(all.size(), single.pairs.size());
  ASSERT_GE(all.size(), 6u);
  std::string matches_shards, geometries_shards;
  for (int i = 3; i >= 1; --i) {  // Any order.
    const std::string tag = std::to_string(i) + "-of-3";
    ImagePairs part;
    ASSERT_TRUE(ReadImagePairs(dir + "/pairs." + tag + ".txt", ids, &part, &error)) << error;
    EXPECT_NEAR(static_cast<double>(part.size()), all.size() / 3.0, 1.0);
    joined.insert(joined.begin(), part.begin(), part.end());
    r = RunMatch(common + "--mode pairs --pairs " + dir + "/pairs." + tag + ".txt --verify --no-consistency --out " + dir +
            "/m." + tag + ".bin --geometries " + dir + "/g." + tag + (i == 2 ? ".txt" : ".bin") + " --threads 1");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    matches_shards += " " + dir + "/m." + tag + ".bin";
    geometries_shards += " " + dir + "/g." + tag + (i == 2 ? ".txt" : ".bin");
  }
  EXPECT_EQ(joined, all);
  r = RunMatch("merge --out " + dir + "/merged.txt" + matches_shards + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunMatch("merge --out " + dir + "/merged_g.txt --matches " + dir + "/merged.txt --cameras " + Cameras() +
          geometries_shards + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(test::ReadFile(dir + "/merged.txt"), test::ReadFile(dir + "/single.txt"));
  EXPECT_EQ(test::ReadFile(dir + "/merged_g.txt"), test::ReadFile(dir + "/single_g.txt"));
}

TEST(MvgMatchShards, ExhaustiveInThreeShardsMergesToTheSingleRun) { ExpectShardsMergeToSingleRun("--mode exhaustive"); }

TEST(MvgMatchShards, RetrievalInThreeShardsMergesToTheSingleRun) {
  ExpectShardsMergeToSingleRun("--mode retrieval --neighbors 3");
}

// Retrieval's pairs: at most N K, the same for any thread count.
TEST(MvgMatchShards, RetrievalPairsAreBoundedAndDeterministic) {
  const std::string dir = test::MakeTempDir();
  std::string lists[2];
  for (int threads : {1, 2}) {
    const std::string path = dir + "/pairs" + std::to_string(threads) + ".txt";
    const test::CommandResult r = RunMatch("--features " + Keypoints() + " --mode retrieval --neighbors 2 --seed 3 " +
                                      "--out-pairs " + path + " -q --threads " + std::to_string(threads));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    lists[threads - 1] = test::ReadFile(path);
  }
  EXPECT_EQ(lists[0], lists[1]);
  const size_t lines = std::count(lists[0].begin(), lists[0].end(), '\n') - 1;  // Minus the comment.
  EXPECT_GE(lines, 12u);  // Every image has 2 neighbours: at least N K / 2 pairs.
  EXPECT_LE(lines, 24u);
}

TEST(MvgMatchShards, BadInput) {
  const std::string dir = test::MakeTempDir();
  const std::string features = "--features " + Keypoints() + " ";
  struct Case {
    std::string args, message;
    int exit_code;
  };
  test::WriteFile(dir + "/unknown.txt", "000001.png 000002.png\n# note\n000003.png missing.png\n");
  test::WriteFile(dir + "/a.txt", "IMAGE 1 1 a.png 0 0 0\n");
  test::WriteFile(dir + "/a_g.txt", "# mvg-match\n");
  const std::vector<Case> cases = {
      {features + "--mode pairs --pairs " + dir + "/unknown.txt --out " + dir + "/out.bin",
       "unknown.txt:3: unknown image 'missing.png'", 1},
      {features + "--mode retrieval --neighbors 0 --out " + dir + "/out.bin", "--neighbors", 2},
      {features + "--mode exhaustive --out-pairs " + dir + "/out.txt --shards 0", "--shards must be >= 1", 2},
      {features + "--mode exhaustive --out " + dir + "/out.bin --shards 2", "--shards N goes with --out-pairs", 2},
      {features + "--mode exhaustive", "--out FILE is required", 2},
      {"merge --out " + dir + "/out.bin " + dir + "/none.bin", "none.bin", 1},
      {"merge --out " + dir + "/out.bin " + dir + "/a.txt " + dir + "/a.txt", "a.txt given twice", 1},
      {"merge --out " + dir + "/out.bin " + dir + "/a.txt " + dir + "/a_g.txt " + Keypoints(), "image 1 (000001.png) differs between", 1},
      {"merge --out " + dir + "/out.bin", "SHARD", 2},
  };
  for (const Case& c : cases) {
    const test::CommandResult r = RunMatch(c.args);
    EXPECT_EQ(r.exit_code, c.exit_code) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(Exists(dir + "/out.bin")) << c.args;
    EXPECT_FALSE(Exists(dir + "/out.txt")) << c.args;
  }
}

}  // namespace
}  // namespace mvg
