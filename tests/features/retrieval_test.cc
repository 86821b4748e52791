// Retrieval pair selection: synthetic places (exact expectations), options
// and errors, determinism over threads, and recall against the true
// co-visibility of a small rendered forward trajectory.
#include "lib/features/retrieval.h"

#include <gtest/gtest.h>

#include <set>

#include "lib/io/features.h"
#include "tests/eval/rendered_scene.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

using Pairs = std::vector<std::pair<image_t, image_t>>;

constexpr int kNeighbors = 10;  // The K.
constexpr size_t kStrongInliers = 100;  // The bar.

// `num_places` places with `per_place` images each; an image's descriptors
// are its place's 300 "landmark" descriptors plus noise, and 100 random ones.
FeatureMatches SyntheticPlaces(int num_places, int per_place, std::mt19937_64& rng) {
  constexpr int kDim = 128;
  std::uniform_int_distribution<int> byte(0, 255);
  std::normal_distribution<double> noise(0, 6);
  FeatureMatches features;
  image_t id = 1;
  for (int p = 0; p < num_places; ++p) {
    std::vector<uint8_t> landmarks(300 * kDim);
    for (auto& v : landmarks) v = byte(rng);
    for (int i = 0; i < per_place; ++i, ++id) {
      ImageKeypoints& image = features.images[id];
      image.image_id = id;
      image.camera_id = 1;
      image.name = "place" + std::to_string(p) + "_" + std::to_string(i) + ".png";
      image.descriptor_dim = kDim;
      for (int k = 0; k < 400; ++k) {
        image.keypoints.push_back(Keypoint{});
        for (int d = 0; d < kDim; ++d) {
          const double value = k < 300 ? landmarks[k * kDim + d] + noise(rng) : byte(rng);
          image.descriptors.push_back(static_cast<uint8_t>(std::clamp(value, 0.0, 255.0)));
        }
      }
    }
  }
  return features;
}

RetrievalOptions Options(int num_neighbors, int num_words) {
  RetrievalOptions options;
  options.num_neighbors = num_neighbors;
  options.num_words = num_words;
  return options;
}

TEST(Retrieval, PairsImagesOfTheSamePlace) {
  auto rng = test::TestRng();
  const int kPlaces = 5, kPerPlace = 4;
  const FeatureMatches features = SyntheticPlaces(kPlaces, kPerPlace, rng);
  RetrievalOptions options = Options(kPerPlace - 1, 16);
  Pairs pairs;
  std::string error;
  RetrievalStats stats;
  ASSERT_TRUE(RetrievePairs(features, options, &pairs, &error, &stats)) << error;
  // Each image's 3 nearest are exactly its place's other images.
  Pairs expected;
  for (int p = 0; p < kPlaces; ++p) {
    for (int i = 0; i < kPerPlace; ++i) {
      for (int j = i + 1; j < kPerPlace; ++j) expected.emplace_back(p * kPerPlace + i + 1, p * kPerPlace + j + 1);
    }
  }
  EXPECT_EQ(pairs, expected);
  EXPECT_EQ(stats.num_images, static_cast<size_t>(kPlaces * kPerPlace));
  EXPECT_EQ(stats.num_descriptors, static_cast<size_t>(kPlaces * kPerPlace * 400));
}

TEST(Retrieval, OutputIsSortedUniqueAndBoundedByK) {
  auto rng = test::TestRng();
  const FeatureMatches features = SyntheticPlaces(3, 5, rng);
  RetrievalOptions options = Options(2, 8);
  Pairs pairs;
  std::string error;
  ASSERT_TRUE(RetrievePairs(features, options, &pairs, &error)) << error;
  EXPECT_TRUE(std::is_sorted(pairs.begin(), pairs.end()));
  EXPECT_EQ((std::set<std::pair<image_t, image_t>>(pairs.begin(), pairs.end()).size()), pairs.size());
  std::map<image_t, int> degree;
  for (const auto& [a, b] : pairs) {
    EXPECT_LT(a, b);
    ++degree[a];
    ++degree[b];
  }
  EXPECT_LE(pairs.size(), 15u * 2);
  EXPECT_EQ(degree.size(), 15u);  // Every image is in some pair.
  for (const auto& [id, d] : degree) EXPECT_GE(d, 2) << id;
}

TEST(Retrieval, SameResultForAnyThreadCount) {
  auto rng = test::TestRng();
  const FeatureMatches features = SyntheticPlaces(6, 3, rng);
  RetrievalOptions options = Options(4, 32);
  options.max_training_descriptors = 5000;  // A real sample.
  Vocabulary one, two;
  Pairs pairs_one, pairs_two;
  std::string error;
  options.num_threads = 1;
  ASSERT_TRUE(TrainVocabulary(features, options, &one, &error)) << error;
  ASSERT_TRUE(RetrievePairs(features, options, &pairs_one, &error)) << error;
  options.num_threads = 3;
  ASSERT_TRUE(TrainVocabulary(features, options, &two, &error)) << error;
  ASSERT_TRUE(RetrievePairs(features, options, &pairs_two, &error)) << error;
  EXPECT_EQ(one.centres, two.centres);
  EXPECT_EQ(pairs_one, pairs_two);
  options.seed = 7;
  Vocabulary other;
  ASSERT_TRUE(TrainVocabulary(features, options, &other, &error)) << error;
  EXPECT_NE(one.centres, other.centres);  // The seed matters.
}

TEST(Retrieval, VladIsUnitNormWithUnitBlocks) {
  auto rng = test::TestRng();
  const FeatureMatches features = SyntheticPlaces(2, 2, rng);
  RetrievalOptions options;
  options.num_words = 4;
  Vocabulary vocabulary;
  std::string error;
  ASSERT_TRUE(TrainVocabulary(features, options, &vocabulary, &error)) << error;
  const ImageKeypoints& image = features.images.at(1);
  const Eigen::VectorXf vlad = EncodeVlad(vocabulary, image.descriptors.data(), image.keypoints.size());
  ASSERT_EQ(vlad.size(), 4 * 128);
  EXPECT_NEAR(vlad.norm(), 1.0, 1e-5);
  int used = 0;
  for (int k = 0; k < 4; ++k) {
    const float block = vlad.segment(k * 128, 128).norm();
    if (block > 0) {
      ++used;
      EXPECT_NEAR(block, 0.5, 1e-5);  // Intra-normalized, then scaled by 1/sqrt(used) = 1/2.
    }
  }
  EXPECT_EQ(used, 4);
  EXPECT_EQ(EncodeVlad(vocabulary, nullptr, 0), Eigen::VectorXf::Zero(4 * 128));
}

TEST(Retrieval, ImagesWithoutDescriptorsGetNoPairs) {
  auto rng = test::TestRng();
  FeatureMatches features = SyntheticPlaces(2, 3, rng);
  ImageKeypoints& empty = features.images[100];
  empty.image_id = 100;
  empty.camera_id = 1;
  empty.name = "empty.png";
  RetrievalOptions options = Options(2, 8);
  Pairs pairs;
  std::string error;
  ASSERT_TRUE(RetrievePairs(features, options, &pairs, &error)) << error;
  for (const auto& [a, b] : pairs) EXPECT_NE(b, 100u);
}

TEST(Retrieval, BadInputIsAnError) {
  RetrievalOptions options;
  Pairs pairs;
  std::string error;
  FeatureMatches none;
  ImageKeypoints& image = none.images[1];
  image.image_id = 1;
  image.name = "a.png";
  image.keypoints.resize(3);
  EXPECT_FALSE(RetrievePairs(none, options, &pairs, &error));
  EXPECT_NE(error.find("no image has descriptors"), std::string::npos) << error;

  auto rng = test::TestRng();
  FeatureMatches mixed = SyntheticPlaces(1, 2, rng);
  ImageKeypoints& odd = mixed.images[50];
  odd.image_id = 50;
  odd.name = "odd.png";
  odd.descriptor_dim = 64;
  odd.keypoints.resize(1);
  odd.descriptors.resize(64);
  EXPECT_FALSE(RetrievePairs(mixed, options, &pairs, &error));
  EXPECT_NE(error.find("odd.png"), std::string::npos) << error;

  FeatureMatches few = SyntheticPlaces(1, 1, rng);
  options.num_words = 401;
  options.max_training_descriptors = 1000;
  EXPECT_FALSE(RetrievePairs(few, options, &pairs, &error));
  EXPECT_NE(error.find("fewer than the 401"), std::string::npos) << error;

  options = RetrievalOptions();
  options.num_neighbors = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = RetrievalOptions();
  options.num_words = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

// The rendered recall check, on the street trajectory (each view overlaps
// only its neighbours along the walls, as in a real capture; orbit and random
// views all see the courtyard's centre): mvg-match extracts and verifies every
// pair (the exhaustive reference, known cameras); retrieval on the same
// keypoints with the K = 10 must find >= 95% of the pairs verified
// with >= 100 inliers.
TEST(Retrieval, RecallOfVerifiedPairsOnRenderedStreetTrajectory) {
  constexpr size_t kViews = 40;
  const std::string dir = test::MakeTempDir();
  // 4 m from the walls: at 40 views the default 3 m meets an object at a
  // corner of this seed's courtyard (PlaceTrajectory's error names the view).
  const std::string scene = dir + "/scene";
  test::CommandResult rendered = test::RunCommand(
      test::ToolPath("render") + " --trajectory street --street-distance 4 --views " + std::to_string(kViews) +
      " --image-size 320x240 --seed 5 --texture-size 512 --supersample 1 --quiet --out " + scene);
  ASSERT_EQ(rendered.exit_code, 0) << rendered.err;
  const std::string match = test::ToolPath("match");
  test::CommandResult r = test::RunCommand(match + " --images " + scene + "/images --mode none --out " + dir +
                                           "/keypoints.bin -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::RunCommand(match + " --features " + dir + "/keypoints.bin --cameras " + scene +
                       "/gt/cameras.txt --verify --out " + dir + "/matches.bin --geometries " + dir +
                       "/geometries.bin -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  FeatureMatches features;
  std::vector<TwoViewGeometry> geometries;
  std::string error;
  ASSERT_TRUE(ReadFeatureMatches(dir + "/keypoints.bin", &features, &error)) << error;
  ASSERT_TRUE(ReadTwoViewGeometries(dir + "/geometries.bin", &geometries, &error)) << error;
  ASSERT_EQ(geometries.size(), kViews * (kViews - 1) / 2);

  RetrievalOptions options;
  options.num_neighbors = kNeighbors;
  Pairs retrieved;
  ASSERT_TRUE(RetrievePairs(features, options, &retrieved, &error)) << error;
  EXPECT_LE(retrieved.size(), kViews * kNeighbors);
  for (size_t min_inliers : {50, 100, 200, 300}) {
    size_t total = 0, found = 0;
    for (const TwoViewGeometry& g : geometries) {
      if (g.inlier_matches.size() < min_inliers) continue;
      ++total;
      found += std::binary_search(retrieved.begin(), retrieved.end(), std::make_pair(g.image_id1, g.image_id2));
    }
    std::printf("K = %d: %zu of %zu pairs with >= %zu inliers retrieved (recall %.3f; %zu pairs of %zu)\n",
                kNeighbors, found, total, min_inliers, total ? double(found) / total : 1.0, retrieved.size(),
                geometries.size());
    if (min_inliers == kStrongInliers) {
      ASSERT_GE(total, 20u);
      EXPECT_GE(static_cast<double>(found) / total, 0.95);
    }
  }
}

}  // namespace
}  // namespace mvg
