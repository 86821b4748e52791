// matches_gen MODEL OUT: the front-end files of a large synthetic scene for
// the memory figures of docs/reliability.md (scripts/tool-memory), from a
// COLMAP model with tracks (bundle_gen's OUT/truth):
//   OUT/keypoints.bin  every observation as a keypoint with a 128-byte
//                      descriptor (the same random descriptor for every
//                      observation of one point, plus noise), no pairs:
//                      mvg-match --features input;
//   OUT/matches.bin    those keypoints and every pair's true matches;
//   OUT/geometries.bin the pairs' true relative poses, all matches inliers;
//   OUT/cameras.txt    the model's cameras: mvg-sfm --matches input.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>

#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "bench/true_matches.h"

namespace mvg {
namespace {

int Fail(const std::string& what) {
  std::fprintf(stderr, "error: %s\n", what.c_str());
  return 1;
}

constexpr uint32_t kDescriptorDim = 128;

int Main(int argc, char** argv) {
  if (argc != 3) return Fail("usage: matches_gen MODEL OUT");
  Reconstruction model;
  std::string error;
  if (!ReadColmapModel(argv[1], &model, &error)) return Fail(error);
  const std::string out = argv[2];
  FeatureMatches features;
  std::mt19937_64 noise_rng(1);
  std::uniform_int_distribution<int> noise(-6, 6);
  for (const auto& [image_id, image] : model.images) {
    ImageKeypoints& keypoints = features.images[image_id];
    keypoints.image_id = image_id;
    keypoints.camera_id = image.camera_id;
    keypoints.name = image.name;
    keypoints.has_shape = true;
    keypoints.descriptor_dim = kDescriptorDim;
    for (const Point2D& point2D : image.points2D) {
      keypoints.keypoints.push_back({point2D.xy, 2.0, 0.5});
      // The point's descriptor (seeded by its id; clutter by its position).
      std::mt19937_64 rng(point2D.HasPoint3D() ? point2D.point3D_id : 1u << 31 | keypoints.keypoints.size());
      for (uint32_t d = 0; d < kDescriptorDim; ++d) {
        keypoints.descriptors.push_back(static_cast<uint8_t>(std::clamp<int>(rng() % 64 + noise(noise_rng), 0, 255)));
      }
    }
  }
  if (!WriteFeatureMatches(features, out + "/keypoints.bin", &error)) return Fail(error);
  std::vector<TwoViewGeometry> geometries;
  AddTrueMatches(model, SIZE_MAX, &features, &geometries);
  const std::string problem = features.Validate();
  if (!problem.empty()) return Fail(problem);
  if (!WriteFeatureMatches(features, out + "/matches.bin", &error) ||
      !WriteTwoViewGeometries(geometries, out + "/geometries.bin", &error) ||
      !WriteColmapCamerasText(model.cameras, out + "/cameras.txt", &error)) {
    return Fail(error);
  }
  size_t num_matches = 0;
  for (const ImagePairMatches& pair : features.pairs) num_matches += pair.matches.size();
  std::printf("%zu images, %zu pairs, %zu matches\n", features.images.size(), features.pairs.size(), num_matches);
  return 0;
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
