#include "lib/eval/match_scoring.h"

#include <gtest/gtest.h>

#include "tests/eval/rendered_scene.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

RigTruth LoadTruth(const std::string& dir) {
  RigTruth truth;
  std::string error;
  EXPECT_TRUE(ReadRigTruth(dir, {}, &truth, &error)) << error;
  return truth;
}

MatchScore Score(const FeatureMatches& features, const RigTruth& truth, int threads = 2) {
  MatchScore score;
  std::string error;
  EXPECT_TRUE(ScoreMatches(features, truth, MatchScoringOptions(), threads, &score, &error)) << error;
  return score;
}

// The rig's own tracks are correct matches. Where neither keypoint of a
// match has planar depth around it (both on the rim of a thin round object)
// every depth hypothesis can miss by more than 2 px; on these scenes that is
// 1 of 5844 orbit matches and none of the forward ones, so at most 1 in 2000
// may be judged wrong.
TEST(MatchScoring, RigTrueTracksAreCorrect) {
  for (const std::string trajectory : {"forward", "orbit"}) {
    const RigTruth truth = LoadTruth(test::RenderedScene(trajectory));
    ASSERT_EQ(truth.views.size(), 6u);
    const FeatureMatches features = TrueTrackMatches(truth.model);
    ASSERT_TRUE(features.Validate().empty()) << features.Validate();
    const MatchScore score = Score(features, truth);
    EXPECT_GT(score.num_matches, 1000u) << trajectory;
    EXPECT_LE(score.num_matches - score.num_correct, score.num_matches / 2000) << trajectory;
    EXPECT_EQ(score.num_no_depth, 0u) << trajectory;
  }
}

// Every fourth match of every pair gets the second keypoint of another match
// (at least 5 px away): exactly those are counted wrong.
TEST(MatchScoring, InjectedWrongMatchesAreCountedWrong) {
  const RigTruth truth = LoadTruth(test::RenderedScene());
  FeatureMatches features = TrueTrackMatches(truth.model);
  size_t injected = 0, total = 0;
  for (ImagePairMatches& pair : features.pairs) {
    const std::vector<Keypoint>& keypoints2 = features.images.at(pair.image_id2).keypoints;
    const std::vector<FeatureMatch> original = pair.matches;
    const size_t n = original.size();
    total += n;
    for (size_t k = 0; k < n; k += 4) {
      const uint32_t other = original[(k + n / 2 + 1) % n].point2D_idx2;
      if ((keypoints2[other].xy - keypoints2[original[k].point2D_idx2].xy).norm() < 5) continue;
      pair.matches[k].point2D_idx2 = other;
      ++injected;
    }
  }
  ASSERT_GT(injected, 200u);
  const MatchScore score = Score(features, truth);
  EXPECT_EQ(score.num_matches, total);
  EXPECT_EQ(score.num_correct, total - injected);
}

// A second keypoint moved by 1.5 px is still correct; moved by 2.5 px it is
// wrong, except where the first keypoint's depth is not planar and the
// reverse transfer (into the first image, at that image's scale) decides.
TEST(MatchScoring, TransferErrorThreshold) {
  const RigTruth truth = LoadTruth(test::RenderedScene());
  const FeatureMatches features = TrueTrackMatches(truth.model);
  const image_t last = features.images.rbegin()->first;  // Always image 2 of its pairs.
  size_t matches_of_last = 0, not_planar = 0;
  for (const ImagePairMatches& pair : features.pairs) {
    if (pair.image_id2 != last) continue;
    matches_of_last += pair.matches.size();
    for (const FeatureMatch& match : pair.matches) {
      const Eigen::Vector2d& xy1 = features.images.at(pair.image_id1).keypoints[match.point2D_idx1].xy;
      if (!InterpolateDepth(truth.views.at(pair.image_id1).depth, xy1, 0.1)) ++not_planar;
    }
  }
  ASSERT_GT(matches_of_last, 100u);
  EXPECT_LT(not_planar, matches_of_last / 10);
  const MatchScore exact = Score(features, truth);
  for (const double shift : {1.5, 2.5}) {
    FeatureMatches shifted = features;
    for (Keypoint& keypoint : shifted.images.at(last).keypoints) {
      keypoint.xy += shift * Eigen::Vector2d(0.6, -0.8);
    }
    const MatchScore score = Score(shifted, truth);
    if (shift < 2) {
      EXPECT_EQ(score.num_correct, exact.num_correct);
    } else {
      EXPECT_GE(score.num_correct, exact.num_correct - matches_of_last);
      EXPECT_LE(score.num_correct, exact.num_correct - matches_of_last + not_planar);
    }
  }
}

TEST(MatchScoring, ThreadCountDoesNotChangeTheScore) {
  const RigTruth truth = LoadTruth(test::RenderedScene());
  FeatureMatches features = TrueTrackMatches(truth.model);
  for (ImagePairMatches& pair : features.pairs) std::reverse(pair.matches.begin() + pair.matches.size() / 2, pair.matches.end());
  const MatchScore one = Score(features, truth, 1), three = Score(features, truth, 3);
  ASSERT_EQ(one.pairs.size(), three.pairs.size());
  for (size_t p = 0; p < one.pairs.size(); ++p) {
    EXPECT_EQ(one.pairs[p].num_correct, three.pairs[p].num_correct);
    EXPECT_EQ(one.pairs[p].num_matches, three.pairs[p].num_matches);
  }
  EXPECT_EQ(one.num_correct, three.num_correct);
}

TEST(MatchScoring, BadInput) {
  const std::string dir = test::RenderedScene();
  RigTruth truth = LoadTruth(dir);
  FeatureMatches features = TrueTrackMatches(truth.model);
  features.images.begin()->second.name = "not_rendered.png";
  MatchScore score;
  std::string error;
  EXPECT_FALSE(ScoreMatches(features, truth, MatchScoringOptions(), 1, &score, &error));
  EXPECT_NE(error.find("not_rendered.png"), std::string::npos) << error;

  MatchScoringOptions bad;
  bad.max_error_px = 0;
  EXPECT_THROW(ScoreMatches(TrueTrackMatches(truth.model), truth, bad, 1, &score, &error), std::invalid_argument);

  // Only the views asked for are loaded; a pair with another one is refused.
  RigTruth partial;
  ASSERT_TRUE(ReadRigTruth(dir, {"000001.png"}, &partial, &error)) << error;
  EXPECT_EQ(partial.views.size(), 1u);
  EXPECT_FALSE(ScoreMatches(TrueTrackMatches(truth.model), partial, MatchScoringOptions(), 1, &score, &error));
  EXPECT_NE(error.find("no ground truth"), std::string::npos) << error;

  EXPECT_FALSE(ReadRigTruth(dir + "/missing", {}, &partial, &error));
  // A truncated depth map is named.
  const std::string broken = test::MakeTempDir();
  ASSERT_EQ(test::RunCommand("cp -r " + dir + "/gt " + dir + "/depth " + broken).exit_code, 0);
  test::WriteFile(broken + "/depth/000002.png.depth", "320&240&1&abc");
  EXPECT_FALSE(ReadRigTruth(broken, {}, &partial, &error));
  EXPECT_NE(error.find("000002.png.depth"), std::string::npos) << error;
}

}  // namespace
}  // namespace mvg
