#include "lib/features/matching.h"

#include <gtest/gtest.h>

#include <set>

#include "lib/features/pair_selection.h"
#include "lib/features/sift.h"
#include "tests/eval/rendered_scene.h"
#include "tests/small_run.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

// Descriptors made of groups of 4 bins (group g: bins 4g..4g+3) set to a
// value: one group at 255 has norm 510, like a RootSIFT uint8 descriptor, and
// dot products are easy to predict.
ImageKeypoints MakeImage(image_t id, const std::vector<std::vector<std::pair<int, int>>>& rows) {
  ImageKeypoints image;
  image.image_id = id;
  image.name = "image" + std::to_string(id);
  image.descriptor_dim = 128;
  for (const auto& entries : rows) {
    image.keypoints.emplace_back();
    std::vector<uint8_t> row(128, 0);
    for (const auto& [group, value] : entries) {
      for (int k = 0; k < 4; ++k) row[4 * group + k] = static_cast<uint8_t>(value);
    }
    image.descriptors.insert(image.descriptors.end(), row.begin(), row.end());
  }
  return image;
}

std::set<std::pair<uint32_t, uint32_t>> AsSet(const std::vector<FeatureMatch>& matches) {
  std::set<std::pair<uint32_t, uint32_t>> out;
  for (const FeatureMatch& m : matches) out.insert({m.point2D_idx1, m.point2D_idx2});
  return out;
}

MatchingOptions BruteForce() {
  MatchingOptions options;
  options.matcher = MatcherType::kBruteForce;
  return options;
}

// COLMAP's rules: distance acos(dot / 512^2) <= 0.7, best < 0.8 x second,
// mutual best.
TEST(Matching, BruteForceFollowsColmapsRules) {
  // Image 1: a (group 0), b (group 1), c (groups 2 and 3 equally), d (group 5).
  const ImageKeypoints image1 = MakeImage(1, {{{0, 255}}, {{1, 255}}, {{2, 255}, {3, 255}}, {{5, 255}}});
  // Image 2: a' (group 0), b' (group 1 with some of group 0), c2 (group 2), c3
  // (group 3), d' far from d (groups 5 and 6: acos(0.70) = 0.795 > 0.7).
  const ImageKeypoints image2 =
      MakeImage(2, {{{0, 255}}, {{1, 255}, {0, 40}}, {{2, 255}}, {{3, 255}}, {{5, 180}, {6, 180}}});
  const std::vector<FeatureMatch> matches = MatchDescriptors(image1, image2, BruteForce());
  // a-a', b-b' pass; c is ambiguous (ratio 1), d is too far.
  EXPECT_EQ(AsSet(matches), (std::set<std::pair<uint32_t, uint32_t>>{{0, 0}, {1, 1}}));
  MatchingOptions loose = BruteForce();
  loose.ratio_test = false;
  loose.max_distance = 1.0;
  // Without the ratio test c matches its first best (c2, the smaller
  // index), and d matches d'.
  EXPECT_EQ(AsSet(MatchDescriptors(image1, image2, loose)),
            (std::set<std::pair<uint32_t, uint32_t>>{{0, 0}, {1, 1}, {2, 2}, {3, 4}}));
  // Mutual check: two keypoints of image 1 wanting the same one of image 2.
  const ImageKeypoints twins = MakeImage(3, {{{0, 255}}, {{0, 240}, {1, 30}}});
  const ImageKeypoints single = MakeImage(4, {{{0, 255}}});
  MatchingOptions no_ratio = BruteForce();
  no_ratio.ratio_test = false;
  EXPECT_EQ(AsSet(MatchDescriptors(twins, single, no_ratio)), (std::set<std::pair<uint32_t, uint32_t>>{{0, 0}}));
  no_ratio.cross_check = false;
  EXPECT_EQ(AsSet(MatchDescriptors(twins, single, no_ratio)),
            (std::set<std::pair<uint32_t, uint32_t>>{{0, 0}, {1, 0}}));
  no_ratio.max_num_matches = 1;
  EXPECT_EQ(MatchDescriptors(twins, single, no_ratio).size(), 1u);
}

TEST(Matching, OptionsAreChecked) {
  MatchingOptions options;
  EXPECT_NO_THROW(options.Check());
  options.max_ratio = 1.5;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = MatchingOptions();
  options.max_distance = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = MatchingOptions();
  options.max_num_matches = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

FeatureMatches ExtractScene(const std::string& trajectory, const std::string& size) {
  const std::string dir = test::RenderedScene(trajectory, 6, size) + "/images";
  FeatureMatches features;
  for (ExtractedImage& image : ExtractImages(dir, ListImageFiles(dir), SiftOptions(), 2)) {
    EXPECT_TRUE(image.ok) << image.error;
    features.images[image.keypoints.image_id] = std::move(image.keypoints);
  }
  return features;
}

// Cascade hashing finds nearly every brute-force match and adds few of its
// own, on real descriptors of a rendered scene. Under MVG_TEST_SMALL the 5
// neighbouring pairs of the same 6 views instead of all 15 (brute force
// over 15 pairs of 640x480 images is most of the test's time under ASan);
// the same bars, which the neighbours, sharing the most, clear as well.
TEST(Matching, CascadeHashingAgreesWithBruteForce) {
  FeatureMatches features = ExtractScene("forward", "640x480");
  std::vector<image_t> ids;
  for (const auto& [id, image] : features.images) ids.push_back(id);
  const ImagePairs pairs = test::SmallRun() ? SequentialPairs(ids, 1) : ExhaustivePairs(ids);
  FeatureMatches brute = features, cascade = features;
  MatchPairs(BruteForce(), pairs, 2, &brute);
  MatchPairs(MatchingOptions(), pairs, 2, &cascade);
  size_t num_brute = 0, num_cascade = 0, common = 0;
  for (size_t p = 0; p < pairs.size(); ++p) {
    const auto b = AsSet(brute.pairs[p].matches);
    num_brute += b.size();
    num_cascade += cascade.pairs[p].matches.size();
    for (const FeatureMatch& m : cascade.pairs[p].matches) common += b.count({m.point2D_idx1, m.point2D_idx2});
  }
  ASSERT_GT(num_brute, 2000u);
  EXPECT_GT(common, num_brute * 90 / 100) << common << " of " << num_brute;
  EXPECT_GT(common, num_cascade * 97 / 100) << common << " of " << num_cascade;
}

// The result does not depend on the thread count; matches are sorted by the
// first index; the pairs come back in the order asked.
TEST(Matching, DeterministicForAnyThreadCount) {
  FeatureMatches features = ExtractScene("forward", "320x240");
  const ImagePairs pairs = {{1, 2}, {1, 3}, {2, 3}, {4, 6}, {5, 6}};
  for (const MatchingOptions& options : {MatchingOptions(), BruteForce()}) {
    FeatureMatches one = features, two = features;
    MatchPairs(options, pairs, 1, &one);
    MatchPairs(options, pairs, 2, &two);
    ASSERT_EQ(one.pairs.size(), pairs.size());
    for (size_t p = 0; p < pairs.size(); ++p) {
      EXPECT_EQ(one.pairs[p].image_id1, pairs[p].first);
      EXPECT_EQ(one.pairs[p].image_id2, pairs[p].second);
      EXPECT_EQ(one.pairs[p].matches, two.pairs[p].matches);
      for (size_t m = 1; m < one.pairs[p].matches.size(); ++m) {
        EXPECT_LT(one.pairs[p].matches[m - 1].point2D_idx1, one.pairs[p].matches[m].point2D_idx1);
      }
    }
    EXPECT_GT(one.pairs[0].matches.size(), 50u);
  }
  EXPECT_THROW(MatchPairs(MatchingOptions(), {{1, 99}}, 1, &features), std::invalid_argument);
}

TEST(PairSelection, ExhaustiveSequentialAndLists) {
  const std::vector<image_t> ids = {1, 2, 3, 4, 5};
  EXPECT_EQ(ExhaustivePairs(ids).size(), 10u);
  EXPECT_EQ(SequentialPairs(ids, 2), (ImagePairs{{1, 2}, {1, 3}, {2, 3}, {2, 4}, {3, 4}, {3, 5}, {4, 5}}));
  EXPECT_THROW(SequentialPairs(ids, 0), std::invalid_argument);
  const std::map<std::string, image_t> id_by_name = {{"a.png", 1}, {"b.png", 2}, {"c.png", 3}};
  const std::map<image_t, std::string> name_by_id = {{1, "a.png"}, {2, "b.png"}, {3, "c.png"}};
  const std::string dir = test::MakeTempDir();
  std::string error;
  // Round trip, duplicates in either order kept once, sorted.
  test::WriteFile(dir + "/pairs.txt", "# pairs\nc.png a.png\n\na.png b.png\nb.png a.png\n");
  ImagePairs pairs;
  ASSERT_TRUE(ReadImagePairs(dir + "/pairs.txt", id_by_name, &pairs, &error)) << error;
  EXPECT_EQ(pairs, (ImagePairs{{1, 2}, {1, 3}}));
  ASSERT_TRUE(WriteImagePairs(pairs, name_by_id, dir + "/out.txt", &error)) << error;
  ImagePairs again;
  ASSERT_TRUE(ReadImagePairs(dir + "/out.txt", id_by_name, &again, &error)) << error;
  EXPECT_EQ(again, pairs);
  // Errors name the file and line.
  test::WriteFile(dir + "/bad.txt", "a.png b.png\nb.png nope.png\n");
  EXPECT_FALSE(ReadImagePairs(dir + "/bad.txt", id_by_name, &pairs, &error));
  EXPECT_NE(error.find("bad.txt:2: unknown image 'nope.png'"), std::string::npos) << error;
  test::WriteFile(dir + "/self.txt", "a.png a.png\n");
  EXPECT_FALSE(ReadImagePairs(dir + "/self.txt", id_by_name, &pairs, &error));
  EXPECT_NE(error.find("self.txt:1:"), std::string::npos) << error;
  test::WriteFile(dir + "/three.txt", "a.png b.png c.png\n");
  EXPECT_FALSE(ReadImagePairs(dir + "/three.txt", id_by_name, &pairs, &error));
  EXPECT_NE(error.find("three.txt:1:"), std::string::npos) << error;
}

}  // namespace
}  // namespace mvg
