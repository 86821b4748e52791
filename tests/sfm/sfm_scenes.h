// Rendered scenes for the mapper's tests: mvg-render's truth (its gt/ model)
// turned into keypoints and verified two-view geometries, with pixel noise
// and outlier matches, as a matcher would deliver them.
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <string>
#include <vector>

#include "lib/eval/match_scoring.h"
#include "lib/eval/model_comparison.h"
#include "lib/io/colmap_model.h"
#include "lib/sfm/jobs.h"
#include "tests/test_util.h"

namespace mvg::test {

// Renders once per process (the folder lives as long as the process) and
// returns the truth. `args` are mvg-render's scene/trajectory/camera flags.
inline Reconstruction RenderedTruth(const std::string& key, const std::string& args) {
  static std::map<std::string, Reconstruction> rendered;
  const auto it = rendered.find(key);
  if (it != rendered.end()) return it->second;
  const char* base = std::getenv("TMPDIR");
  const std::string dir = std::string(base ? base : "/tmp") + "/mvg_sfm_test." + std::to_string(getpid()) + "/" + key;
  RunCommand("rm -rf '" + dir + "' && mkdir -p '" + dir + "'");
  const CommandResult result = RunCommand(ToolPath("render") + " " + args +
                                          " --supersample 1 --texture-size 256 --quiet --threads 2 --out " + dir);
  EXPECT_EQ(result.exit_code, 0) << result.err;
  Reconstruction truth;
  std::string error;
  EXPECT_TRUE(ReadColmapModel(dir + "/gt", &truth, &error)) << error;
  RunCommand("rm -rf '" + dir + "'");
  rendered[key] = truth;
  return truth;
}

struct SceneMatches {
  FeatureMatches features;
  std::vector<TwoViewGeometry> geometries;
};

// The truth's tracks as matches (TrueTrackMatches), keypoints moved by
// Gaussian noise of sigma_px, and outlier_ratio x (true matches) random
// wrong matches added to every pair, verified by VerifyPairs with the true
// cameras (calibrated) or without cameras (F and H only) when
// `calibrated` is false. Image ids are shifted by id_offset.
inline SceneMatches NoisyVerifiedMatches(const Reconstruction& truth, double sigma_px, double outlier_ratio,
                                         bool calibrated, uint64_t seed, image_t id_offset = 0) {
  FeatureMatches exact = TrueTrackMatches(truth);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sigma_px);
  SceneMatches scene;
  for (auto& [id, image] : exact.images) {
    for (Keypoint& kp : image.keypoints) kp.xy += Eigen::Vector2d(noise(rng), noise(rng));
    image.image_id = id + id_offset;
    scene.features.images[id + id_offset] = image;
  }
  for (ImagePairMatches pair : exact.pairs) {
    const size_t n1 = exact.images.at(pair.image_id1).keypoints.size();
    const size_t n2 = exact.images.at(pair.image_id2).keypoints.size();
    const size_t num_outliers = static_cast<size_t>(outlier_ratio * pair.matches.size());
    for (size_t k = 0; k < num_outliers; ++k) {
      pair.matches.push_back({static_cast<uint32_t>(rng() % n1), static_cast<uint32_t>(rng() % n2)});
    }
    pair.image_id1 += id_offset;
    pair.image_id2 += id_offset;
    scene.features.pairs.push_back(std::move(pair));
  }
  std::map<camera_t, Camera> cameras;
  if (calibrated) cameras = truth.cameras;
  TwoViewGeometryOptions options;
  options.ransac.random_seed = seed;
  scene.geometries = VerifyPairs(options, 2, scene.features, cameras, nullptr);
  return scene;
}

// CompareModels of the model with the truth (sim3 alignment).
inline ModelComparison CompareWithTruth(const Reconstruction& model, const Reconstruction& truth) {
  ModelComparison comparison;
  std::string error;
  EXPECT_TRUE(CompareModels(model, truth, ModelComparisonOptions(), nullptr, &comparison, &error)) << error;
  return comparison;
}

}  // namespace mvg::test
