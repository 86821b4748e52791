// Splitting a pair list into shards, and merging shard outputs back into
// the single run's file byte for byte.
#include "lib/features/pair_shards.h"

#include <gtest/gtest.h>

#include "lib/io/features.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

TEST(SplitPairs, BalancedConsecutiveAndComplete) {
  ImagePairs pairs;
  for (image_t a = 1; a <= 8; ++a) {
    for (image_t b = a + 1; b <= 8; ++b) pairs.emplace_back(a, b);
  }
  for (int n : {1, 2, 3, 5, 28, 40}) {
    const std::vector<ImagePairs> shards = SplitPairs(pairs, n);
    ASSERT_EQ(shards.size(), static_cast<size_t>(n));
    ImagePairs joined;
    size_t smallest = pairs.size(), largest = 0;
    for (const ImagePairs& shard : shards) {
      joined.insert(joined.end(), shard.begin(), shard.end());
      smallest = std::min(smallest, shard.size());
      largest = std::max(largest, shard.size());
    }
    EXPECT_EQ(joined, pairs) << n;
    EXPECT_LE(largest - smallest, 1u) << n;
  }
  EXPECT_EQ(SplitPairs(pairs, 3)[0].size(), 10u);  // 28 = 10 + 9 + 9.
  EXPECT_EQ(SplitPairs(pairs, 3)[2].size(), 9u);
  EXPECT_THROW(SplitPairs(pairs, 0), std::invalid_argument);
}

TEST(SplitPairs, ShardPaths) {
  EXPECT_EQ(ShardPath("out/pairs.txt", 2, 3), "out/pairs.2-of-3.txt");
  EXPECT_EQ(ShardPath("pairs", 1, 3), "pairs.1-of-3");
  EXPECT_EQ(ShardPath("a.b/pairs", 3, 3), "a.b/pairs.3-of-3");
  EXPECT_EQ(ShardPath("dir/.hidden", 1, 2), "dir/.hidden.1-of-2");
  EXPECT_EQ(ShardPath("m.bin", 1, 2), "m.1-of-2.bin");
}

// Five images with keypoints and descriptors, and the matches of every pair.
FeatureMatches AllPairs(std::mt19937_64& rng) {
  FeatureMatches features;
  std::uniform_real_distribution<double> pixel(0, 640);
  std::uniform_int_distribution<int> byte(0, 255);
  for (image_t id = 1; id <= 5; ++id) {
    ImageKeypoints& image = features.images[id];
    image.image_id = id;
    image.camera_id = 1 + id % 2;
    image.name = "view" + std::to_string(id) + ".png";
    image.has_shape = true;
    image.descriptor_dim = 4;
    for (int k = 0; k < 20; ++k) {
      image.keypoints.push_back(Keypoint{test::DrawVector2(pixel, rng), 1.5 + k, 0.1 * k});
      for (int d = 0; d < 4; ++d) image.descriptors.push_back(byte(rng));
    }
  }
  for (image_t a = 1; a <= 5; ++a) {
    for (image_t b = a + 1; b <= 5; ++b) {
      ImagePairMatches pair;
      pair.image_id1 = a;
      pair.image_id2 = b;
      for (uint32_t m = 0; m < (a * b) % 7; ++m) pair.matches.push_back({m, (m * 3) % 20});
      features.pairs.push_back(pair);
    }
  }
  return features;
}

// Shard s of the single run: every image, the pairs of shard s.
std::vector<FeatureMatches> Shards(const FeatureMatches& single, int n) {
  std::vector<FeatureMatches> shards(n);
  const size_t base = single.pairs.size() / n, extra = single.pairs.size() % n;
  size_t begin = 0;
  for (int s = 0; s < n; ++s) {
    shards[s].images = single.images;
    const size_t size = base + (static_cast<size_t>(s) < extra ? 1 : 0);
    shards[s].pairs.assign(single.pairs.begin() + begin, single.pairs.begin() + begin + size);
    begin += size;
  }
  return shards;
}

TEST(MergeShards, MatchesEqualTheSingleRunByteForByte) {
  auto rng = test::TestRng();
  const FeatureMatches single = AllPairs(rng);
  const std::string dir = test::MakeTempDir();
  std::string error;
  for (const std::string ext : {".txt", ".bin"}) {
    ASSERT_TRUE(WriteFeatureMatches(single, dir + "/single" + ext, &error, "mvg-match 0.1.0")) << error;
    // Shards written, read back (as the tool does), merged in any order.
    std::vector<FeatureMatches> shards = Shards(single, 3);
    std::swap(shards[0], shards[2]);
    std::vector<std::string> names;
    for (size_t s = 0; s < shards.size(); ++s) {
      names.push_back(dir + "/shard" + std::to_string(s) + ext);
      ASSERT_TRUE(WriteFeatureMatches(shards[s], names.back(), &error, "mvg-match 0.1.0")) << error;
      ASSERT_TRUE(ReadFeatureMatches(names.back(), &shards[s], &error)) << error;
    }
    FeatureMatches merged;
    ASSERT_TRUE(MergeFeatureMatches(&shards, names, &merged, &error)) << error;
    ASSERT_TRUE(WriteFeatureMatches(merged, dir + "/merged" + ext, &error, "mvg-match 0.1.0")) << error;
    EXPECT_EQ(test::ReadFile(dir + "/merged" + ext), test::ReadFile(dir + "/single" + ext)) << ext;
  }
}

TEST(MergeShards, ShardsMayHoldOnlyTheImagesTheyUse) {
  auto rng = test::TestRng();
  const FeatureMatches single = AllPairs(rng);
  std::vector<FeatureMatches> shards = Shards(single, 2);
  shards[0].images.erase(5);  // Shard 0 = pairs (1,2)..(2,4): image 5 unused.
  std::string error;
  FeatureMatches merged;
  ASSERT_TRUE(MergeFeatureMatches(&shards, {"s0", "s1"}, &merged, &error)) << error;
  EXPECT_EQ(merged.images.size(), 5u);
  EXPECT_EQ(merged.pairs.size(), single.pairs.size());
  EXPECT_EQ(merged.Validate(), "");
}

TEST(MergeShards, DifferentImagesOrOverlappingPairsAreErrors) {
  auto rng = test::TestRng();
  const FeatureMatches single = AllPairs(rng);
  std::string error;
  FeatureMatches merged;

  std::vector<FeatureMatches> shards = Shards(single, 3);
  shards[2].images.at(4).keypoints[3].xy.x() += 1e-9;
  EXPECT_FALSE(MergeFeatureMatches(&shards, {"s0", "s1", "s2"}, &merged, &error));
  EXPECT_NE(error.find("image 4 (view4.png) differs between s0 and s2"), std::string::npos) << error;

  shards = Shards(single, 3);
  shards[1].images.at(2).descriptors[0] ^= 1;
  EXPECT_FALSE(MergeFeatureMatches(&shards, {"s0", "s1", "s2"}, &merged, &error));
  EXPECT_NE(error.find("differs between s0 and s1"), std::string::npos) << error;

  shards = Shards(single, 3);
  ImagePairMatches flipped = shards[0].pairs[0];
  std::swap(flipped.image_id1, flipped.image_id2);
  shards[2].pairs.push_back(flipped);
  EXPECT_FALSE(MergeFeatureMatches(&shards, {"s0", "s1", "s2"}, &merged, &error));
  EXPECT_NE(error.find("pair 1 2 in s0 and in s2"), std::string::npos) << error;
}

std::vector<TwoViewGeometry> Geometries(const FeatureMatches& features) {
  std::vector<TwoViewGeometry> geometries;
  for (const ImagePairMatches& pair : features.pairs) {
    TwoViewGeometry g;
    g.image_id1 = pair.image_id1;
    g.image_id2 = pair.image_id2;
    g.config = pair.matches.size() >= 3 ? TwoViewConfig::kCalibrated : TwoViewConfig::kDegenerate;
    if (g.config == TwoViewConfig::kCalibrated) {
      g.E = Eigen::Matrix3d::Random();
      g.F = Eigen::Matrix3d::Random();
      // A rotation whose quaternion is unit only up to rounding: reading
      // must keep it as written for the merge to reproduce the bytes.
      g.cam2_from_cam1 = Rigid3d(Eigen::Quaterniond(0.865298516764748, 0.00046043154881765736, 0.47127129625506076,
                                                    0.17076776690462009),
                                 Eigen::Vector3d(-0.86531601734759722, -0.17026338079887399, 0.47142186126719932));
      g.inlier_matches.assign(pair.matches.begin(), pair.matches.end() - 1);
      g.num_in_front = g.inlier_matches.size();
    }
    geometries.push_back(g);
  }
  return geometries;
}

TEST(MergeShards, GeometriesEqualTheSingleRunByteForByte) {
  auto rng = test::TestRng();
  const FeatureMatches features = AllPairs(rng);
  const std::vector<TwoViewGeometry> single = Geometries(features);
  const std::string dir = test::MakeTempDir();
  std::string error;
  for (const std::string ext : {".txt", ".bin"}) {
    ASSERT_TRUE(WriteTwoViewGeometries(single, dir + "/single" + ext, &error, "mvg-match 0.1.0")) << error;
    std::vector<std::vector<TwoViewGeometry>> shards = {
        {single.begin() + 7, single.end()}, {single.begin(), single.begin() + 4}, {single.begin() + 4, single.begin() + 7}};
    std::vector<std::string> names;
    for (size_t s = 0; s < shards.size(); ++s) {
      names.push_back(dir + "/shard" + std::to_string(s) + ext);
      ASSERT_TRUE(WriteTwoViewGeometries(shards[s], names.back(), &error, "mvg-match 0.1.0")) << error;
      ASSERT_TRUE(ReadTwoViewGeometries(names.back(), &shards[s], &error)) << error;
    }
    std::vector<TwoViewGeometry> merged;
    ASSERT_TRUE(MergeTwoViewGeometries(&shards, names, &merged, &error)) << error;
    ASSERT_TRUE(WriteTwoViewGeometries(merged, dir + "/merged" + ext, &error, "mvg-match 0.1.0")) << error;
    EXPECT_EQ(test::ReadFile(dir + "/merged" + ext), test::ReadFile(dir + "/single" + ext)) << ext;
  }
  std::vector<std::vector<TwoViewGeometry>> overlapping = {{single[0], single[1]}, {single[1]}};
  std::vector<TwoViewGeometry> merged;
  EXPECT_FALSE(MergeTwoViewGeometries(&overlapping, {"g0", "g1"}, &merged, &error));
  EXPECT_NE(error.find("geometry of pair 1 3 in g0 and in g1"), std::string::npos) << error;
}

TEST(MergeShardFiles, KindsFilesAndErrors) {
  auto rng = test::TestRng();
  const FeatureMatches single = AllPairs(rng);
  const std::vector<TwoViewGeometry> geometries = Geometries(single);
  const std::string dir = test::MakeTempDir();
  std::string error;
  ASSERT_TRUE(WriteFeatureMatches(single, dir + "/single.txt", &error, "mvg-match 0.1.0")) << error;
  ASSERT_TRUE(WriteTwoViewGeometries(geometries, dir + "/single_g.bin", &error)) << error;
  // Four shards of which the last is empty (fewer pairs than shards is allowed).
  std::vector<FeatureMatches> shards = Shards(single, 3);
  shards.push_back(FeatureMatches{single.images, {}});
  std::vector<std::string> matches, geoms;
  size_t begin = 0;
  for (size_t s = 0; s < shards.size(); ++s) {
    matches.push_back(dir + "/m" + std::to_string(s) + ".txt");
    geoms.push_back(dir + "/g" + std::to_string(s) + (s % 2 ? ".bin" : ".txt"));  // Forms may mix.
    ASSERT_TRUE(WriteFeatureMatches(shards[s], matches.back(), &error, "shard")) << error;
    const std::vector<TwoViewGeometry> part(geometries.begin() + begin,
                                            geometries.begin() + begin + shards[s].pairs.size());
    begin += shards[s].pairs.size();
    ASSERT_TRUE(WriteTwoViewGeometries(part, geoms.back(), &error, "shard")) << error;
  }
  EXPECT_EQ(DetectShardFileKind(matches[0]), ShardFileKind::kMatches);
  EXPECT_EQ(DetectShardFileKind(geoms[0]), ShardFileKind::kGeometries);
  EXPECT_EQ(DetectShardFileKind(geoms[1]), ShardFileKind::kGeometries);
  EXPECT_EQ(DetectShardFileKind(geoms[3]), ShardFileKind::kGeometries);  // Binary: the magic.
  MergeSummary summary;
  ASSERT_TRUE(MergeShardFiles(matches, dir + "/merged.txt", "mvg-match 0.1.0", &summary, &error)) << error;
  EXPECT_EQ(summary.kind, ShardFileKind::kMatches);
  EXPECT_EQ(summary.num_images, 5u);
  EXPECT_EQ(summary.num_pairs, 10u);
  EXPECT_EQ(test::ReadFile(dir + "/merged.txt"), test::ReadFile(dir + "/single.txt"));
  ASSERT_TRUE(MergeShardFiles(geoms, dir + "/merged_g.bin", "", &summary, &error)) << error;
  EXPECT_EQ(summary.kind, ShardFileKind::kGeometries);
  EXPECT_EQ(test::ReadFile(dir + "/merged_g.bin"), test::ReadFile(dir + "/single_g.bin"));

  EXPECT_FALSE(MergeShardFiles({matches[0], geoms[1]}, dir + "/bad.txt", "", &summary, &error));
  EXPECT_NE(error.find("different kinds"), std::string::npos) << error;
  EXPECT_FALSE(MergeShardFiles({matches[0], dir + "/none.txt"}, dir + "/bad.txt", "", &summary, &error));
  EXPECT_NE(error.find("none.txt: cannot open"), std::string::npos) << error;
  EXPECT_FALSE(MergeShardFiles({matches[0], matches[0]}, dir + "/bad.txt", "", &summary, &error));
  EXPECT_NE(error.find("m0.txt given twice"), std::string::npos) << error;
  EXPECT_FALSE(MergeShardFiles({matches[0], matches[1], dir + "/./m0.txt"}, dir + "/bad.txt", "", &summary,
                               &error));  // The same file by another name: its pairs overlap.
  EXPECT_NE(error.find("shards must not overlap"), std::string::npos) << error;
  // A truncated shard: the reader's error, nothing written.
  const std::string text = test::ReadFile(matches[1]);
  test::WriteFile(dir + "/cut.txt", text.substr(0, text.size() / 2));
  EXPECT_FALSE(MergeShardFiles({matches[0], dir + "/cut.txt"}, dir + "/bad.txt", "", &summary, &error));
  EXPECT_NE(error.find("cut.txt"), std::string::npos) << error;
  EXPECT_NE(test::RunCommand("test -e " + dir + "/bad.txt").exit_code, 0);
}

}  // namespace
}  // namespace mvg
