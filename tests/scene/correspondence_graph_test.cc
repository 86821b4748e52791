#include "lib/scene/correspondence_graph.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "lib/scene/features.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {
namespace {

bool SameElements(const std::vector<TrackElement>& a, const std::vector<TrackElement>& b) { return a == b; }

// Three images: a chain 1:0 - 2:0 - 3:0 and a second track 1:1 - 2:1.
CorrespondenceGraph ThreeImages() {
  CorrespondenceGraph graph;
  graph.AddImage(1, 3);
  graph.AddImage(2, 2);
  graph.AddImage(3, 4);
  EXPECT_EQ(graph.AddCorrespondences(1, 2, {{0, 0}, {1, 1}}), 2u);
  EXPECT_EQ(graph.AddCorrespondences(3, 2, {{0, 0}}), 1u);
  return graph;
}

TEST(CorrespondenceGraph, CountsAndDirectCorrespondences) {
  const CorrespondenceGraph graph = ThreeImages();
  EXPECT_EQ(graph.NumImages(), 3u);
  EXPECT_EQ(graph.NumPoints2D(3), 4u);
  EXPECT_EQ(graph.NumObservationsForImage(1), 2u);
  EXPECT_EQ(graph.NumObservationsForImage(2), 2u);
  EXPECT_EQ(graph.NumCorrespondencesForImage(2), 3u);  // 2:0 has two, 2:1 one.
  EXPECT_EQ(graph.NumCorrespondencesBetweenImages(2, 1), 2u);
  EXPECT_EQ(graph.NumCorrespondencesBetweenImages(1, 3), 0u);
  EXPECT_TRUE(SameElements(graph.FindCorrespondences(2, 0), {{1, 0}, {3, 0}}));
  EXPECT_TRUE(graph.FindCorrespondences(1, 2).empty());
  EXPECT_FALSE(graph.HasCorrespondences(3, 3));
  const auto& pairs = graph.ImagePairs();
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs.begin()->first, std::make_pair(image_t(1), image_t(2)));
  EXPECT_EQ(pairs.at({2, 3}), 1u);
  const std::vector<FeatureMatch> between = graph.FindCorrespondencesBetweenImages(2, 1);
  ASSERT_EQ(between.size(), 2u);
  EXPECT_EQ(between[0], (FeatureMatch{0, 0}));
  EXPECT_EQ(between[1], (FeatureMatch{1, 1}));
}

TEST(CorrespondenceGraph, TransitiveCorrespondencesFollowTheChain) {
  const CorrespondenceGraph graph = ThreeImages();
  EXPECT_TRUE(SameElements(graph.FindTransitiveCorrespondences(1, 0, 1), {{2, 0}}));
  EXPECT_TRUE(SameElements(graph.FindTransitiveCorrespondences(1, 0, 2), {{2, 0}, {3, 0}}));
  EXPECT_TRUE(SameElements(graph.FindTransitiveCorrespondences(1, 0, 10), {{2, 0}, {3, 0}}));
  EXPECT_TRUE(graph.FindTransitiveCorrespondences(1, 2, 3).empty());
}

TEST(CorrespondenceGraph, SecondLinkIntoTheSameImageIsSkipped) {
  CorrespondenceGraph graph;
  graph.AddImage(1, 2);
  graph.AddImage(2, 2);
  // 1:0 matched to 2:0 and again to 2:1; the repeat of (1, 1) is skipped too.
  EXPECT_EQ(graph.AddCorrespondences(1, 2, {{0, 0}, {0, 1}, {1, 1}, {1, 1}}), 2u);
  EXPECT_TRUE(SameElements(graph.FindCorrespondences(1, 0), {{2, 0}}));
  EXPECT_TRUE(SameElements(graph.FindCorrespondences(2, 1), {{1, 1}}));
  EXPECT_EQ(graph.NumCorrespondencesBetweenImages(1, 2), 2u);
}

TEST(CorrespondenceGraph, ProgrammerErrorsThrow) {
  CorrespondenceGraph graph;
  graph.AddImage(1, 2);
  graph.AddImage(2, 2);
  EXPECT_THROW(graph.AddImage(1, 5), std::invalid_argument);
  EXPECT_THROW(graph.AddCorrespondences(1, 1, {{0, 1}}), std::invalid_argument);
  EXPECT_THROW(graph.AddCorrespondences(1, 3, {{0, 0}}), std::invalid_argument);
  EXPECT_THROW(graph.AddCorrespondences(1, 2, {{0, 2}}), std::invalid_argument);
  EXPECT_THROW(graph.FindCorrespondences(1, 2), std::invalid_argument);
  EXPECT_THROW(graph.NumPoints2D(7), std::invalid_argument);
}

TEST(CorrespondenceGraph, BuiltFromVerifiedInliersOnly) {
  FeatureMatches features;
  for (image_t id : {1, 2, 3}) {
    ImageKeypoints& image = features.images[id];
    image.image_id = id;
    image.name = "image" + std::to_string(id);
    image.keypoints.resize(5);
  }
  TwoViewGeometry verified;
  verified.image_id1 = 1;
  verified.image_id2 = 2;
  verified.config = TwoViewConfig::kCalibrated;
  verified.inlier_matches = {{0, 1}, {2, 3}};
  TwoViewGeometry degenerate;
  degenerate.image_id1 = 2;
  degenerate.image_id2 = 3;
  degenerate.config = TwoViewConfig::kDegenerate;
  const CorrespondenceGraph graph = BuildCorrespondenceGraph(features, {verified, degenerate});
  EXPECT_EQ(graph.NumImages(), 3u);
  EXPECT_EQ(graph.NumCorrespondencesBetweenImages(1, 2), 2u);
  EXPECT_EQ(graph.NumCorrespondencesForImage(3), 0u);
  TwoViewGeometry unknown = verified;
  unknown.image_id2 = 9;
  EXPECT_THROW(BuildCorrespondenceGraph(features, {unknown}), std::invalid_argument);
}

}  // namespace
}  // namespace mvg
