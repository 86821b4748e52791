// Keypoint accuracy of mvg-match's SIFT beside COLMAP's on the same images
// (docs/match.md "Keypoint accuracy"): offsets of paired keypoints per
// octave, reprojection errors of each set against a reference model's
// tracks, and Sampson errors of verified matches under the reference poses.
// Run by scripts/sift-accuracy; a measurement program, not a benchmark.
//
//   sift_accuracy OURS.bin COLMAP.db REFERENCE_DIR [OURS_MATCHES.bin OURS_GEOMETRIES.bin]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "lib/eval/keypoint_accuracy.h"
#include "lib/io/colmap_database.h"
#include "lib/io/colmap_model.h"
#include "lib/io/features.h"

namespace {

using namespace mvg;

std::map<std::string, const ImageKeypoints*> ByName(const FeatureMatches& features) {
  std::map<std::string, const ImageKeypoints*> by_name;
  for (const auto& [id, image] : features.images) by_name[image.name] = &image;
  return by_name;
}

void PrintOffsetRow(const std::string& label, const std::vector<KeypointOffset>& offsets) {
  const OffsetSummary s = SummarizeOffsets(offsets);
  std::printf("| %s | %zu | %+.4f | %+.4f | %+.4f | %+.4f | %.3f | %.3f |\n", label.c_str(), s.count, s.mean_dx,
              s.mean_dy, s.median_dx, s.median_dy, s.std_dx, s.std_dy);
}

void PrintSampsonRow(const std::string& label, std::vector<double> errors) {
  if (errors.empty()) {
    std::printf("| %s | 0 | | | |\n", label.c_str());
    return;
  }
  double sum = 0;
  size_t within_1 = 0;
  for (double e : errors) {
    sum += e;
    within_1 += e <= 1.0;
  }
  const size_t n = errors.size();
  std::sort(errors.begin(), errors.end());
  std::printf("| %s | %zu | %.4f | %.4f | %.4f | %.2f%% |\n", label.c_str(), n, sum / n, Median(errors),
              errors[static_cast<size_t>(0.9 * (n - 1))], 100.0 * within_1 / n);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4 && argc != 6) {
    std::fprintf(stderr,
                 "usage: %s OURS_KEYPOINTS COLMAP_DB REFERENCE_MODEL_DIR [OURS_MATCHES OURS_GEOMETRIES]\n"
                 "  OURS_KEYPOINTS: mvg-match --mode none output; COLMAP_DB: after colmap feature_extractor\n"
                 "  (and a matcher, for the Sampson table); OURS_GEOMETRIES: mvg-match --verify output.\n",
                 argv[0]);
    return 2;
  }
  std::string error;
  FeatureMatches ours;
  ColmapDatabase colmap;
  Reconstruction reference;
  if (!ReadFeatureMatches(argv[1], &ours, &error) || !ReadColmapDatabase(argv[2], &colmap, &error) ||
      !ReadColmapModel(argv[3], &reference, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  const auto ours_by_name = ByName(ours), colmap_by_name = ByName(colmap.features);

  // Offsets COLMAP - ours of mutual nearest keypoints within 2 px and a
  // scale factor of 2^(1/6) (half a scale level), per octave of ours.
  constexpr double kMaxDistancePx = 2.0;
  const double kMaxScaleRatio = std::pow(2.0, 1.0 / 6);
  std::map<int, std::vector<KeypointOffset>> by_octave;
  std::vector<KeypointOffset> all;
  size_t ours_count = 0, colmap_count = 0;
  for (const auto& [name, keypoints] : ours_by_name) {
    const auto it = colmap_by_name.find(name);
    if (it == colmap_by_name.end()) continue;
    ours_count += keypoints->keypoints.size();
    colmap_count += it->second->keypoints.size();
    for (const KeypointOffset& o : PairKeypoints(*keypoints, *it->second, kMaxDistancePx, kMaxScaleRatio)) {
      by_octave[ScaleOctave(o.scale)].push_back(o);
      all.push_back(o);
    }
  }
  std::printf("keypoints: ours %zu, COLMAP %zu (%zu images)\n\n", ours_count, colmap_count, ours_by_name.size());
  std::printf("offset COLMAP - ours of mutual nearest keypoints (<= %.0f px, scale within 2^(1/6))\n\n",
              kMaxDistancePx);
  std::printf("| octave (ours) | pairs | mean dx | mean dy | median dx | median dy | std dx | std dy |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- |\n");
  for (const auto& [octave, offsets] : by_octave) PrintOffsetRow(std::to_string(octave), offsets);
  PrintOffsetRow("all", all);

  std::printf("\nreference tracks re-observed by each set's nearest keypoint (<= %.0f px), DLT, reprojected\n\n",
              kMaxDistancePx);
  std::printf("| keypoints | tracks | observations | mean px | median px | rms px |\n");
  std::printf("| --- | --- | --- | --- | --- | --- |\n");
  std::map<std::string, ImageKeypoints> reference_keypoints;
  for (const auto& [id, image] : reference.images) {
    ImageKeypoints& k = reference_keypoints[image.name];
    for (const Point2D& p : image.points2D) k.keypoints.push_back({p.xy, 0, 0});
  }
  std::map<std::string, const ImageKeypoints*> reference_by_name;
  for (const auto& [name, k] : reference_keypoints) reference_by_name[name] = &k;
  const std::pair<const char*, const std::map<std::string, const ImageKeypoints*>*> sets[] = {
      {"reference's own 2D points", &reference_by_name}, {"COLMAP 3.8 feature_extractor", &colmap_by_name},
      {"ours (mvg-match)", &ours_by_name}};
  for (const auto& [label, set] : sets) {
    const ReprojectionSummary r = ReprojectReferenceTracks(reference, *set, kMaxDistancePx);
    std::printf("| %s | %zu | %zu | %.4f | %.4f | %.4f |\n", label, r.tracks, r.observations, r.mean_px,
                r.median_px, r.rms_px);
  }

  std::printf("\nSampson error (px) of verified inlier matches under the reference's relative poses\n\n");
  std::printf("| matches | inliers | mean px | median px | 90%% px | <= 1 px |\n");
  std::printf("| --- | --- | --- | --- | --- | --- |\n");
  if (!colmap.geometries.empty()) {
    PrintSampsonRow("COLMAP 3.8 exhaustive_matcher", ReferenceSampsonErrorsPx(reference, colmap.features, colmap.geometries));
  }
  if (argc == 6) {
    FeatureMatches matches;
    std::vector<TwoViewGeometry> geometries;
    if (!ReadFeatureMatches(argv[4], &matches, &error) || !ReadTwoViewGeometries(argv[5], &geometries, &error)) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      return 1;
    }
    PrintSampsonRow("ours (mvg-match --verify)", ReferenceSampsonErrorsPx(reference, matches, geometries));
  }
  return 0;
}
