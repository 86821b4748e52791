// Rendered scenes for the mapper's tests: mvg-render's truth (its gt/ model)
// turned into keypoints and verified two-view geometries, with pixel noise
// and outlier matches, as a matcher would deliver them.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "lib/eval/match_scoring.h"
#include "lib/eval/model_comparison.h"
#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "lib/sfm/jobs.h"
#include "tests/small_run.h"
#include "tests/test_util.h"

namespace mvg::test {

// The folder shared by the test processes of this build (ctest runs every
// test case in its own process): scenes and their verified matches are
// made once and reused, written to a temporary name and renamed into place
// so concurrent processes never read half a scene.
// It lives in the build tree (beside bin/), under the test binary's name and
// a fingerprint of it and of mvg-render (size and modification time): a
// rebuild of either (a change to lib/, which the test links statically, or
// to the renderer or to these scenes) starts afresh instead of mapping the
// geometries an older build verified, and removes that build's folders.
// MVG_TEST_SMALL's smaller scenes have a folder of their own. Made (and the
// stale folders removed) once per process.
inline std::string MakeSceneCacheDir() {
  namespace fs = std::filesystem;
  const std::string render = ToolPath("render");
  const fs::path self = fs::read_symlink("/proc/self/exe");
  std::string stamp;
  for (const fs::path& file : {self, fs::path(render)}) {
    std::error_code ec;
    stamp += std::to_string(fs::file_size(file, ec)) + ":" +
             std::to_string(fs::last_write_time(file, ec).time_since_epoch().count()) + ";";
  }
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016zx", std::hash<std::string>()(stamp));
  const std::string parent = render.substr(0, render.rfind('/')) + "/../tests/sfm_scene_cache" +
                             (SmallRun() ? "_small" : "");
  const std::string name = self.filename().string() + "-" + hex;
  std::error_code ec;
  fs::create_directories(parent + "/" + name, ec);
  std::vector<fs::path> stale;
  for (const fs::directory_entry& entry : fs::directory_iterator(parent, ec)) {
    const std::string other = entry.path().filename().string();
    if (other != name && other.rfind(self.filename().string() + "-", 0) == 0) stale.push_back(entry.path());
  }
  for (const fs::path& path : stale) fs::remove_all(path, ec);
  return parent + "/" + name;
}
inline const std::string& SceneCacheDir() {
  static const std::string dir = MakeSceneCacheDir();
  return dir;
}

// mvg-render's truth (gt/) for `args` (its scene/trajectory/camera flags),
// rendered on first use under `key`.
inline Reconstruction RenderedTruth(const std::string& key, const std::string& args) {
  const std::string dir = SceneCacheDir() + "/" + key;
  Reconstruction truth;
  std::string error;
  if (!ReadColmapModel(dir + "/gt", &truth, &error)) {
    const std::string tmp = dir + ".tmp." + std::to_string(getpid());
    RunCommand("rm -rf '" + tmp + "' && mkdir -p '" + tmp + "'");
    const CommandResult result = RunCommand(ToolPath("render") + " " + args +
                                            " --supersample 1 --texture-size 256 --quiet --threads 2 --out " + tmp);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    RunCommand("rm -rf '" + tmp + "/images' '" + tmp + "/depth'; mv -T '" + tmp + "' '" + dir + "' 2>/dev/null || rm -rf '" +
               tmp + "'");
    truth = Reconstruction();
    EXPECT_TRUE(ReadColmapModel(dir + "/gt", &truth, &error)) << error;
  }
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
// Pairs sharing fewer than kMinTrueMatches points are left out (a matcher's
// verification would reject most of them; they only cost time here).
constexpr size_t kMinTrueMatches = 30;
// max_id_gap > 0 keeps only pairs whose ids differ by at most that much
// around the loop (a sequential matcher's pairs on a closed orbit).
inline SceneMatches NoisyVerifiedMatches(const Reconstruction& truth, double sigma_px, double outlier_ratio,
                                         bool calibrated, uint64_t seed, image_t id_offset = 0,
                                         image_t max_id_gap = 0) {
  FeatureMatches exact = TrueTrackMatches(truth);
  const image_t n = static_cast<image_t>(truth.images.size());
  exact.pairs.erase(std::remove_if(exact.pairs.begin(), exact.pairs.end(),
                                   [&](const ImagePairMatches& p) {
                                     const image_t gap = p.image_id2 > p.image_id1 ? p.image_id2 - p.image_id1
                                                                                   : p.image_id1 - p.image_id2;
                                     const bool far = max_id_gap > 0 && std::min(gap, n - gap) > max_id_gap;
                                     return far || p.matches.size() < kMinTrueMatches;
                                   }),
                    exact.pairs.end());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sigma_px);
  SceneMatches scene;
  for (auto& [id, image] : exact.images) {
    for (Keypoint& kp : image.keypoints) kp.xy += test::DrawVector2(noise, rng);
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

// NoisyVerifiedMatches made once for `key` (its arguments must not vary for
// one key) and read back from the scene cache afterwards: the binary
// matches and geometries files round-trip bit-exactly.
inline SceneMatches CachedNoisyVerifiedMatches(const std::string& key, const Reconstruction& truth, double sigma_px,
                                               double outlier_ratio, bool calibrated, uint64_t seed,
                                               image_t id_offset = 0, image_t max_id_gap = 0) {
  const std::string base = SceneCacheDir() + "/" + key;
  SceneMatches scene;
  std::string error;
  if (ReadFeatureMatches(base + ".matches.bin", &scene.features, &error) &&
      ReadTwoViewGeometries(base + ".geometries.bin", &scene.geometries, &error)) {
    return scene;
  }
  scene = NoisyVerifiedMatches(truth, sigma_px, outlier_ratio, calibrated, seed, id_offset, max_id_gap);
  const std::string tmp = base + ".tmp." + std::to_string(getpid());
  EXPECT_TRUE(WriteFeatureMatches(scene.features, tmp + ".matches.bin", &error)) << error;
  EXPECT_TRUE(WriteTwoViewGeometries(scene.geometries, tmp + ".geometries.bin", &error)) << error;
  // Geometries first: a reader that finds the matches finds both.
  std::rename((tmp + ".geometries.bin").c_str(), (base + ".geometries.bin").c_str());
  std::rename((tmp + ".matches.bin").c_str(), (base + ".matches.bin").c_str());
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
