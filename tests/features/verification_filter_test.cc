#include "lib/features/verification_filter.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace mvg {
namespace {

// Five calibrated images with random poses; every pair verified with its true
// relative rotation and 40 inliers of 50 matches.
struct FivePosedImages {
  FeatureMatches features;
  std::map<camera_t, Camera> cameras;
  std::vector<TwoViewGeometry> geometries;
  std::vector<Rigid3d> cams_from_world;
  FivePosedImages() {
    std::mt19937_64 rng = test::TestRng();
    cameras[1] = Camera::CreateDefault(1, CameraModelId::kPinhole, 500, 640, 480);
    for (image_t id = 1; id <= 5; ++id) {
      ImageKeypoints& image = features.images[id];
      image.image_id = id;
      image.camera_id = 1;
      image.name = "image" + std::to_string(id);
      image.keypoints.resize(50);
      cams_from_world.push_back(test::RandomRigid3d(rng));
    }
    for (image_t id1 = 1; id1 <= 5; ++id1) {
      for (image_t id2 = id1 + 1; id2 <= 5; ++id2) {
        ImagePairMatches pair{id1, id2, {}};
        for (uint32_t k = 0; k < 50; ++k) pair.matches.push_back({k, k});
        features.pairs.push_back(pair);
        TwoViewGeometry g;
        g.image_id1 = id1;
        g.image_id2 = id2;
        g.config = TwoViewConfig::kCalibrated;
        g.cam2_from_cam1 = cams_from_world[id2 - 1] * cams_from_world[id1 - 1].Inverse();
        g.inlier_matches.assign(pair.matches.begin(), pair.matches.begin() + 40);
        geometries.push_back(g);
      }
    }
  }
  size_t Index(image_t id1, image_t id2) const {
    for (size_t p = 0; p < features.pairs.size(); ++p) {
      if (features.pairs[p].image_id1 == id1 && features.pairs[p].image_id2 == id2) return p;
    }
    return features.pairs.size();
  }
};

TEST(PairConsistency, ConsistentPairsAreKept) {
  FivePosedImages s;
  const PairConsistencyStats stats = RejectInconsistentPairs(PairConsistencyOptions(), s.features, s.cameras, &s.geometries);
  EXPECT_EQ(stats.num_triplets, 10u);
  EXPECT_EQ(stats.num_bad_triplets, 0u);
  for (const TwoViewGeometry& g : s.geometries) EXPECT_EQ(g.inlier_matches.size(), 40u);
}

// A pair with a wrong rotation (30 degrees off) breaks its 3 triplets and is
// the only one rejected; an UNCALIBRATED pair between calibrated images is
// rejected by the known-cameras rule; the ratio rule rejects a pair with too
// few inliers for its matches.
TEST(PairConsistency, WrongPairsAreRejected) {
  FivePosedImages s;
  const size_t wrong = s.Index(2, 4), uncalibrated = s.Index(1, 5), thin = s.Index(3, 5);
  s.geometries[wrong].cam2_from_cam1.rotation =
      s.geometries[wrong].cam2_from_cam1.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(0.52, Eigen::Vector3d::UnitY()));
  s.geometries[uncalibrated].config = TwoViewConfig::kUncalibrated;
  s.geometries[thin].inlier_matches.resize(10);
  PairConsistencyOptions options;
  options.min_inlier_ratio = 0.5;
  const PairConsistencyStats stats = RejectInconsistentPairs(options, s.features, s.cameras, &s.geometries);
  EXPECT_EQ(stats.num_rejected_uncalibrated, 1u);
  EXPECT_EQ(stats.num_rejected_ratio, 1u);
  EXPECT_EQ(stats.num_rejected_cycles, 1u);
  for (size_t p = 0; p < s.geometries.size(); ++p) {
    const bool rejected = p == wrong || p == uncalibrated || p == thin;
    EXPECT_EQ(s.geometries[p].inlier_matches.empty(), rejected) << p;
    if (rejected) EXPECT_EQ(s.geometries[p].config, TwoViewConfig::kDegenerate);
  }
  // Without cameras nothing is judged by the camera and cycle rules.
  FivePosedImages u;
  u.geometries[u.Index(1, 5)].config = TwoViewConfig::kUncalibrated;
  const PairConsistencyStats none = RejectInconsistentPairs(PairConsistencyOptions(), u.features, {}, &u.geometries);
  EXPECT_EQ(none.num_rejected_uncalibrated + none.num_rejected_cycles, 0u);
  PairConsistencyOptions bad;
  bad.max_cycle_error_deg = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace mvg
