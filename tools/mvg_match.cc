// mvg-match: SIFT features of a folder of images, matched over image pairs,
// optionally verified (mvg-essential's two-view geometry) and exported to a
// COLMAP database; or a COLMAP database converted to mvg's files.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <set>

#include "lib/features/matching.h"
#include "lib/features/pair_selection.h"
#include "lib/features/pair_shards.h"
#include "lib/features/retrieval.h"
#include "lib/features/sift.h"
#include "lib/features/verification_filter.h"
#include "lib/io/colmap_database.h"
#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "lib/sfm/jobs.h"
#include "lib/util/progress.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

constexpr const char* kDescription =
    "Extract SIFT keypoints (OpenCV 4.6, COLMAP's options) and RootSIFT uint8 descriptors from every image of a "
    "folder (ids 1..N in sorted name order; unreadable images are named and skipped), match them over the "
    "image pairs of --mode (ratio test, mutual best match, maximum distance, cascade hashing or brute force), "
    "and write keypoints and matches (docs/formats.md). With --verify, every pair is verified as mvg-essential "
    "does and pairs that the known cameras and the other pairs contradict are rejected (docs/match.md); "
    "--colmap-db writes a COLMAP 3.8 database for `colmap mapper`. --from-colmap-db converts a COLMAP "
    "database to our matches and geometries instead. Output is identical for any --threads.";

constexpr const char* kFooter = R"(Examples:
  mvg-match --images data/orbit/images --out matches.bin
  mvg-match --images data/orbit/images --out matches.bin --verify --geometries geometries.bin \
      --cameras data/orbit/gt/cameras.txt --colmap-db database.db --threads 2
  mvg-match --images video/ --mode sequential --overlap 5 --out matches.bin
  mvg-match --images photos/ --mode pairs --pairs pairs.txt --out matches.txt
  mvg-match --features keypoints.bin --out matches.bin          # keypoints from an earlier run
  mvg-match --features keypoints.bin --mode retrieval --neighbors 10 --out matches.bin
  # One job as 3 independent runs (docs/retrieval.md):
  mvg-match --features keypoints.bin --mode retrieval --neighbors 10 --out-pairs pairs.txt --shards 3
  mvg-match --features keypoints.bin --mode pairs --pairs pairs.1-of-3.txt --out matches.1-of-3.bin
  mvg-match merge --out matches.bin matches.1-of-3.bin matches.2-of-3.bin matches.3-of-3.bin
  mvg-match --images photos/ --mode none --out keypoints.bin     # extraction only
  mvg-match --from-colmap-db colmap/database.db --out matches.bin --geometries geometries.bin

Exit status: 0 on success (also with skipped images), 1 on bad input, 2 on bad usage.)";

enum class PairMode { kExhaustive, kSequential, kPairs, kRetrieval, kNone };

const EnumNames<PairMode> kModes = {{"exhaustive", PairMode::kExhaustive},
                                    {"sequential", PairMode::kSequential},
                                    {"pairs", PairMode::kPairs},
                                    {"retrieval", PairMode::kRetrieval},
                                    {"none", PairMode::kNone}};
const EnumNames<MatcherType> kMatchers = {{"cascade", MatcherType::kCascadeHash},
                                          {"brute", MatcherType::kBruteForce}};

struct Settings {
  std::string images_dir, features_path, out_path, pairs_path, geometries_path, cameras_path, colmap_db_path;
  std::string from_colmap_db, out_cameras;
  std::string camera_model = "SIMPLE_RADIAL";
  PairMode mode = PairMode::kExhaustive;
  int overlap = 10;
  bool verify = false;
  int threads = 0;
  uint64_t seed = 0;
  bool no_ratio_test = false, no_cross_check = false, no_refine = false, no_consistency = false;
  SiftOptions sift;
  MatchingOptions matching;
  TwoViewGeometryOptions verification;  // max_error_px: VerificationMaxErrorPx unless given.
  PairConsistencyOptions consistency;
  RetrievalOptions retrieval;
  std::string out_pairs;  // --out-pairs: the selected pair list (and --shards files).
  int shards = 1;
};

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// --- Pair selection -------------------------------------------------------
// --mode retrieval: each image with its --neighbors most similar others by
// VLAD over the images' own descriptors (docs/retrieval.md).
ImagePairs RetrievalPairs(const Settings& s, const FeatureMatches& features) {
  RetrievalOptions options = s.retrieval;
  options.seed = s.seed;
  options.num_threads = s.threads;
  ImagePairs pairs;
  std::string error;
  RetrievalStats stats;
  Progress progress("images encoded for retrieval", features.images.size());
  if (!RetrievePairs(features, options, &pairs, &error, &stats, [&](size_t done) { progress.Update(done); })) {
    throw ToolError(error);
  }
  progress.Finish();
  Log(1, "mvg-match: retrieval: %zu pairs for %zu images (K = %d, query expansion %d; %d words from %zu of %zu descriptors, %d k-means "
      "iterations); training %.2f s, encoding %.2f s, ranking %.2f s\n", pairs.size(), stats.num_images,
      options.num_neighbors, options.query_expansion, options.num_words, stats.num_training_descriptors, stats.num_descriptors,
      stats.kmeans_iterations_run, stats.train_time_s, stats.encode_time_s, stats.rank_time_s);
  return pairs;
}

// The header of the matches and geometries files: no command line, so that
// shards merged with `mvg-match merge` equal a single run byte for byte (and
// --threads does not show in the files).
std::string MatchFileComment() { return std::string("mvg-match ") + MVG_VERSION; }

// --out-pairs: the pair list, and with --shards N its N consecutive parts.
void WritePairLists(const Settings& s, const FeatureMatches& features, const ImagePairs& pairs) {
  std::map<image_t, std::string> names;
  for (const auto& [id, image] : features.images) names[id] = image.name;
  const std::string comment = MatchFileComment() + " pairs (" + EnumName(kModes, s.mode) + ")";
  std::string error;
  if (!WriteImagePairs(pairs, names, s.out_pairs, &error, comment)) throw ToolError(error);
  if (s.shards > 1) {
    const std::vector<ImagePairs> parts = SplitPairs(pairs, s.shards);
    for (int i = 0; i < s.shards; ++i) {
      const std::string path = ShardPath(s.out_pairs, i + 1, s.shards);
      const std::string part_comment = comment + ", shard " + std::to_string(i + 1) + " of " + std::to_string(s.shards);
      if (!WriteImagePairs(parts[i], names, path, &error, part_comment)) throw ToolError(error);
    }
  }
  Log(1, "mvg-match: wrote %zu pairs to %s%s\n", pairs.size(), s.out_pairs.c_str(),
      s.shards > 1 ? (" and " + std::to_string(s.shards) + " shards " + ShardPath(s.out_pairs, 1, s.shards) + " ...")
                         .c_str()
                   : "");
}

// The consistency rules of a single run (RejectInconsistentPairs) on merged
// geometries: the shards ran with --no-consistency, since the rules look at
// triplets of pairs that different shards hold. `matches_path` is the merged
// matches file; the calibrated cameras are those of --cameras that its
// images use (as a single run with --cameras takes them).
void ApplyConsistencyToMerged(const Settings& s, const std::string& matches_path,
                              std::vector<TwoViewGeometry>* geometries) {
  RequireFile(matches_path, "merged matches file");
  FeatureMatches features;
  std::string error;
  if (!ReadFeatureMatches(matches_path, &features, &error)) throw ToolError(error);
  bool same_pairs = features.pairs.size() == geometries->size();
  for (size_t p = 0; same_pairs && p < geometries->size(); ++p) {
    same_pairs = features.pairs[p].image_id1 == (*geometries)[p].image_id1 &&
                 features.pairs[p].image_id2 == (*geometries)[p].image_id2;
  }
  if (!same_pairs) {
    throw ToolError(matches_path + ": its pairs are not those of the geometries shards",
                    "give the merge of the same shard runs' --out files");
  }
  std::map<camera_t, Camera> calibrated;
  if (!s.cameras_path.empty()) {
    RequireFile(s.cameras_path, "cameras file");
    std::map<camera_t, Camera> cameras;
    if (!ReadColmapCameras(s.cameras_path, &cameras, &error)) throw ToolError(error);
    for (const auto& [id, image] : features.images) {
      const auto it = cameras.find(image.camera_id);
      if (it != cameras.end()) calibrated[it->first] = it->second;
    }
  }
  const PairConsistencyStats stats = RejectInconsistentPairs(s.consistency, features, calibrated, geometries);
  Log(1, "mvg-match merge: consistency rules rejected %zu pairs (%zu contradicting their known cameras, %zu too few "
      "inliers, %zu rotation cycles)\n", stats.num_rejected_uncalibrated + stats.num_rejected_ratio +
      stats.num_rejected_cycles, stats.num_rejected_uncalibrated, stats.num_rejected_ratio, stats.num_rejected_cycles);
}

// `mvg-match merge --out FILE SHARD...`: the shards' matches (or geometries)
// files joined into the file one run over all their pairs writes; with
// --matches, geometries also go through the consistency rules.
int MergeShards(const Settings& s, const std::string& out_path, const std::string& matches_path,
                const std::vector<std::string>& shard_paths) {
  for (const std::string& path : shard_paths) RequireFile(path, "shard file");
  std::string error;
  if (!matches_path.empty()) {
    std::vector<std::vector<TwoViewGeometry>> shards(shard_paths.size());
    for (size_t i = 0; i < shard_paths.size(); ++i) {
      if (DetectShardFileKind(shard_paths[i]) == ShardFileKind::kMatches) {
        throw ToolError(shard_paths[i] + ": a matches file; --matches goes with merging geometries shards");
      }
      if (!ReadTwoViewGeometries(shard_paths[i], &shards[i], &error)) throw ToolError(error);
    }
    std::vector<TwoViewGeometry> geometries;
    if (!MergeTwoViewGeometries(&shards, shard_paths, &geometries, &error)) throw ToolError(error);
    ApplyConsistencyToMerged(s, matches_path, &geometries);
    if (!WriteTwoViewGeometries(geometries, out_path, &error, MatchFileComment())) throw ToolError(error);
    Log(1, "mvg-match merge: %zu shards, %zu geometries -> %s\n", shard_paths.size(), geometries.size(),
        out_path.c_str());
    return 0;
  }
  MergeSummary summary;
  if (!MergeShardFiles(shard_paths, out_path, MatchFileComment(), &summary, &error)) throw ToolError(error);
  if (summary.kind == ShardFileKind::kMatches) {
    Log(1, "mvg-match merge: %zu shards, %zu images, %zu pairs -> %s\n", shard_paths.size(), summary.num_images,
        summary.num_pairs, out_path.c_str());
  } else {
    Log(1, "mvg-match merge: %zu shards, %zu geometries -> %s\n", shard_paths.size(), summary.num_pairs,
        out_path.c_str());
  }
  return 0;
}

// The pairs to match, (id1 < id2) sorted. Retrieval (--mode retrieval, the
// `retrieval` branch: lib/features/retrieval.h) plugs in here as one more
// mode returning the same vector.
ImagePairs SelectPairs(const Settings& s, const FeatureMatches& features) {
  std::vector<image_t> ids;
  std::map<std::string, image_t> id_by_name;
  for (const auto& [id, image] : features.images) {
    ids.push_back(id);
    id_by_name[image.name] = id;
  }
  switch (s.mode) {
    case PairMode::kExhaustive: return ExhaustivePairs(ids);
    case PairMode::kSequential: return SequentialPairs(ids, s.overlap);
    case PairMode::kPairs: {
      ImagePairs pairs;
      std::string error;
      if (!ReadImagePairs(s.pairs_path, id_by_name, &pairs, &error)) throw ToolError(error);
      return pairs;
    }
    case PairMode::kRetrieval: return RetrievalPairs(s, features);
    case PairMode::kNone: return {};
  }
  return {};
}

// --- Features ---------------------------------------------------------------
// Extracts every image of the folder; skipped images are reported by name.
// Fills image sizes for the cameras.
void ExtractFolder(const Settings& s, FeatureMatches* features, std::map<image_t, std::pair<int, int>>* sizes,
                   std::vector<std::string>* skipped) {
  const std::vector<std::string> names = ListImageFiles(s.images_dir);
  if (names.empty()) {
    throw ToolError("no images in " + s.images_dir,
                    "expected files OpenCV reads (.jpg, .png, .tif, .bmp, .pgm, ...) directly in the folder");
  }
  Log(1, "mvg-match: extracting SIFT from %zu images of %s\n", names.size(), s.images_dir.c_str());
  Progress progress("images extracted", names.size());
  std::vector<ExtractedImage> extracted =
      ExtractImages(s.images_dir, names, s.sift, s.threads, [&](size_t done) { progress.Update(done); });
  progress.Finish();
  for (ExtractedImage& image : extracted) {
    if (!image.ok) {
      Log(0, "warning: skipped %s\n", image.error.c_str());
      skipped->push_back(image.name);
      continue;
    }
    (*sizes)[image.keypoints.image_id] = {image.width, image.height};
    Log(2, "image %u %s: %dx%d, %zu keypoints\n", image.keypoints.image_id, image.name.c_str(), image.width,
        image.height, image.keypoints.keypoints.size());
    features->images[image.keypoints.image_id] = std::move(image.keypoints);
  }
  if (features->images.empty()) throw ToolError("none of the " + std::to_string(names.size()) + " images of " +
                                                s.images_dir + " could be read");
}

void ReadFeaturesFile(const std::string& path, FeatureMatches* features) {
  RequireFile(path, "features file");
  std::string error;
  if (!ReadFeatureMatches(path, features, &error)) throw ToolError(error);
  for (const auto& [id, image] : features->images) {
    if (!image.keypoints.empty() && image.descriptor_dim != 128) {
      throw ToolError(path + ": image " + std::to_string(id) + " has DESCRIPTOR_DIM " +
                      std::to_string(image.descriptor_dim) + "; matching needs 128-byte SIFT descriptors");
    }
  }
  features->pairs.clear();
}

// --- Cameras ----------------------------------------------------------------
// With --cameras: one camera for every image, or camera id = image id. Else
// one camera per image size, COLMAP's default: focal 1.2 x the larger side,
// principal point at the centre, zero distortion. *known: the cameras that
// count as calibrated (COLMAP's prior_focal_length).
std::map<camera_t, Camera> AssignCameras(const Settings& s, const std::map<image_t, std::pair<int, int>>& sizes,
                                         FeatureMatches* features, std::set<camera_t>* known) {
  std::map<camera_t, Camera> cameras;
  std::string error;
  if (!s.cameras_path.empty()) {
    if (!ReadColmapCameras(s.cameras_path, &cameras, &error)) throw ToolError(error);
    if (cameras.empty()) throw ToolError(s.cameras_path + ": no cameras");
    for (auto& [id, image] : features->images) {
      const camera_t camera_id = cameras.size() == 1 ? cameras.begin()->first : static_cast<camera_t>(id);
      const auto it = cameras.find(camera_id);
      if (it == cameras.end()) {
        throw ToolError(s.cameras_path + ": no camera " + std::to_string(camera_id) + " for image " +
                            std::to_string(id) + " (" + image.name + ")",
                        "give one camera for every image, or one per image with camera id = image id");
      }
      const auto size = sizes.find(id);
      if (size != sizes.end() && (it->second.width != static_cast<uint64_t>(size->second.first) ||
                                  it->second.height != static_cast<uint64_t>(size->second.second))) {
        throw ToolError(s.cameras_path + ": camera " + std::to_string(camera_id) + " is " +
                        std::to_string(it->second.width) + "x" + std::to_string(it->second.height) + " but image " +
                        image.name + " is " + std::to_string(size->second.first) + "x" +
                        std::to_string(size->second.second));
      }
      image.camera_id = camera_id;
      known->insert(camera_id);
    }
    return cameras;
  }
  if (sizes.empty()) return cameras;  // --features: the file's camera ids stay.
  const CameraModelId model = *CameraModelIdFromName(s.camera_model);
  std::map<std::pair<int, int>, camera_t> camera_of_size;
  for (auto& [id, image] : features->images) {
    const std::pair<int, int> size = sizes.at(id);
    auto it = camera_of_size.find(size);
    if (it == camera_of_size.end()) {
      const camera_t camera_id = static_cast<camera_t>(camera_of_size.size() + 1);
      it = camera_of_size.emplace(size, camera_id).first;
      cameras[camera_id] = Camera::CreateDefault(camera_id, model, 1.2 * std::max(size.first, size.second),
                                                 size.first, size.second);
    }
    image.camera_id = it->second;
  }
  return cameras;
}

// --- COLMAP import ------------------------------------------------------------
int ImportColmap(const Settings& s) {
  RequireFile(s.from_colmap_db, "COLMAP database");
  ColmapDatabase database;
  std::string error;
  if (!ReadColmapDatabase(s.from_colmap_db, &database, &error)) throw ToolError(error);
  if (!WriteFeatureMatches(database.features, s.out_path, &error, MatchFileComment())) throw ToolError(error);
  if (!s.geometries_path.empty() &&
      !WriteTwoViewGeometries(database.geometries, s.geometries_path, &error, MatchFileComment())) {
    throw ToolError(error);
  }
  if (!s.out_cameras.empty()) {
    if (!WriteColmapCamerasText(database.cameras, s.out_cameras, &error)) throw ToolError(error);
  }
  if (!s.colmap_db_path.empty() && !WriteColmapDatabase(database, s.colmap_db_path, &error)) throw ToolError(error);
  size_t num_keypoints = 0, num_matches = 0, num_inliers = 0;
  for (const auto& [id, image] : database.features.images) num_keypoints += image.keypoints.size();
  for (const auto& pair : database.features.pairs) num_matches += pair.matches.size();
  for (const auto& g : database.geometries) num_inliers += g.inlier_matches.size();
  Log(1, "mvg-match: %s: %zu cameras, %zu images, %zu keypoints, %zu pairs with %zu matches, %zu geometries with "
      "%zu inliers -> %s\n", s.from_colmap_db.c_str(), database.cameras.size(), database.features.images.size(),
      num_keypoints, database.features.pairs.size(), num_matches, database.geometries.size(), num_inliers,
      s.out_path.c_str());
  return 0;
}

// --- The run ------------------------------------------------------------------
void CheckSettings(Settings& s) {
  s.matching.ratio_test = !s.no_ratio_test;
  s.matching.cross_check = !s.no_cross_check;
  s.matching.seed = s.seed;
  s.verification.refine = !s.no_refine;
  s.verification.ransac.random_seed = s.seed;
  CheckOptions([&] { s.sift.Check(); }, {{"max_num_features", "--max-features"},
                                         {"max_num_orientations", "--max-orientations"},
                                         {"max_image_size", "--max-image-size"},
                                         {"num_octaves", "--octaves"},
                                         {"octave_resolution", "--octave-resolution"},
                                         {"peak_threshold", "--peak-threshold"},
                                         {"edge_threshold", "--edge-threshold"}});
  CheckOptions([&] { s.matching.Check(); }, {{"max_ratio", "--max-ratio"},
                                             {"max_distance", "--max-distance"},
                                             {"max_num_matches", "--max-matches"},
                                             {"cascade_num_candidates", "--cascade-candidates"}});
  CheckOptions([&] { s.verification.Check(); }, {{"max_error_px", "--max-error-px"},
                                                 {"min_num_inliers", "--min-inliers"},
                                                 {"confidence", "--confidence"},
                                                 {"max_num_trials", "--max-trials"}});
  CheckOptions([&] { s.consistency.Check(); }, {{"min_inlier_ratio", "--min-inlier-ratio"},
                                                {"max_cycle_error_deg", "--max-cycle-error-deg"}});
  if (s.overlap < 1) throw UsageError("--overlap must be >= 1 (got " + std::to_string(s.overlap) + ")");
  CheckOptions([&] { s.retrieval.Check(); },
               {{"num_neighbors", "--neighbors"}, {"query_expansion", "--query-expansion"}});
  if (s.shards < 1) throw UsageError("--shards must be >= 1 (got " + std::to_string(s.shards) + ")");
  if (s.shards > 1 && s.out_pairs.empty()) throw UsageError("--shards N goes with --out-pairs FILE");
  if (s.out_path.empty() && s.out_pairs.empty()) throw UsageError("--out FILE is required (or --out-pairs FILE)");
  if (!CameraModelIdFromName(s.camera_model)) {
    throw UsageError("--camera-model: unknown model '" + s.camera_model + "'", "one of " + AllCameraModelNames());
  }
  // An output over an input, or two outputs on one file (#16: --features K
  // --out K replaced the keypoints), and unwritable outputs: before any work.
  RequireDistinctFiles({{"--out", s.out_path}, {"--geometries", s.geometries_path}, {"--colmap-db", s.colmap_db_path},
                        {"--out-pairs", s.out_pairs}, {"--out-cameras", s.out_cameras}, {"--features", s.features_path},
                        {"--pairs", s.pairs_path}, {"--cameras", s.cameras_path}, {"--from-colmap-db", s.from_colmap_db}});
  for (const auto& [flag, path] : std::vector<std::pair<std::string, std::string>>{
           {"--out", s.out_path}, {"--geometries", s.geometries_path}, {"--colmap-db", s.colmap_db_path},
           {"--out-pairs", s.out_pairs}, {"--out-cameras", s.out_cameras}}) {
    PrepareOutputFile(flag, path);
  }
  if (!s.from_colmap_db.empty()) {
    if (!s.images_dir.empty() || !s.features_path.empty() || s.verify) {
      throw UsageError("--from-colmap-db converts a database; it takes no --images, --features or --verify");
    }
    return;
  }
  if (s.images_dir.empty() == s.features_path.empty()) throw UsageError("give exactly one of --images and --features");
  if (!s.images_dir.empty()) RequireDir(s.images_dir, "images folder");
  if (!s.out_cameras.empty()) throw UsageError("--out-cameras goes with --from-colmap-db");
  if ((s.mode == PairMode::kPairs) != !s.pairs_path.empty()) {
    throw UsageError("--pairs FILE goes with --mode pairs, and --mode pairs needs it");
  }
  if (!s.pairs_path.empty()) RequireFile(s.pairs_path, "pairs file");
  if (!s.cameras_path.empty()) RequireFile(s.cameras_path, "cameras file");
  if (s.verify != !s.geometries_path.empty()) throw UsageError("--verify and --geometries FILE go together");
  if (!s.colmap_db_path.empty() && !s.features_path.empty() && s.cameras_path.empty()) {
    throw UsageError("--colmap-db with --features needs --cameras (the image sizes are not in a features file)");
  }
}

int Run(Settings s) {
  CheckSettings(s);
  if (!s.from_colmap_db.empty()) return ImportColmap(s);
  const auto start = std::chrono::steady_clock::now();
  FeatureMatches features;
  std::map<image_t, std::pair<int, int>> sizes;
  std::vector<std::string> skipped;
  if (!s.images_dir.empty()) {
    ExtractFolder(s, &features, &sizes, &skipped);
  } else {
    ReadFeaturesFile(s.features_path, &features);
  }
  const double extract_s = Seconds(start);
  std::set<camera_t> known;
  const std::map<camera_t, Camera> cameras = AssignCameras(s, sizes, &features, &known);

  const ImagePairs pairs = SelectPairs(s, features);
  if (!s.out_pairs.empty()) WritePairLists(s, features, pairs);
  if (s.out_path.empty()) return 0;  // --out-pairs only: the lists are the job.
  const auto match_start = std::chrono::steady_clock::now();
  if (!pairs.empty()) {
    Log(1, "mvg-match: matching %zu pairs (%s)\n", pairs.size(), EnumName(kMatchers, s.matching.matcher).c_str());
    Progress progress("pairs matched", pairs.size());
    MatchPairs(s.matching, pairs, s.threads, &features, [&](size_t done) { progress.Update(done); });
    progress.Finish();
  }
  const double match_s = Seconds(match_start);

  std::vector<TwoViewGeometry> geometries;
  PairConsistencyStats consistency_stats;
  const auto verify_start = std::chrono::steady_clock::now();
  if (s.verify) {
    std::map<camera_t, Camera> calibrated;
    for (camera_t id : known) calibrated[id] = cameras.at(id);
    Log(1, "mvg-match: verifying %zu pairs (%s)\n", features.pairs.size(),
        calibrated.empty() ? "uncalibrated: F and H" : "calibrated: E, F and H");
    Progress progress("pairs verified", features.pairs.size());
    std::vector<TwoViewStats> stats;
    geometries = VerifyPairs(s.verification, s.threads, features, calibrated, &stats,
                             [&](size_t done) { progress.Update(done); });
    progress.Finish();
    if (!s.no_consistency) {
      consistency_stats = RejectInconsistentPairs(s.consistency, features, calibrated, &geometries);
    }
  }
  const double verify_s = Seconds(verify_start);

  // Every output is complete in memory before the first is written.
  std::string error;
  if (!WriteFeatureMatches(features, s.out_path, &error, MatchFileComment())) throw ToolError(error);
  if (s.verify && !WriteTwoViewGeometries(geometries, s.geometries_path, &error, MatchFileComment())) {
    throw ToolError(error);
  }
  if (!s.colmap_db_path.empty()) {
    ColmapDatabase database;
    database.cameras = cameras;
    database.cameras_with_prior_focal_length = known;
    database.features = features;
    database.geometries = geometries;
    if (!WriteColmapDatabase(database, s.colmap_db_path, &error)) throw ToolError(error);
  }

  size_t num_keypoints = 0, num_matches = 0, num_inliers = 0, num_verified = 0;
  for (const auto& [id, image] : features.images) num_keypoints += image.keypoints.size();
  for (const auto& pair : features.pairs) num_matches += pair.matches.size();
  for (const auto& g : geometries) {
    num_inliers += g.inlier_matches.size();
    num_verified += !g.inlier_matches.empty();
  }
  Log(1, "mvg-match: %zu images (%zu skipped%s%s), %zu keypoints; %zu pairs, %zu matches; extraction %.2f s, "
      "matching %.2f s\n", features.images.size(), skipped.size(), skipped.empty() ? "" : ": ",
      [&] { std::string list; for (const auto& n : skipped) list += (list.empty() ? "" : ", ") + n; return list; }().c_str(),
      num_keypoints, features.pairs.size(), num_matches, extract_s, match_s);
  if (s.verify) {
    const PairConsistencyStats& c = consistency_stats;
    Log(1, "mvg-match: %zu of %zu pairs verified, %zu inlier matches (%zu pairs rejected by the consistency rules: "
        "%zu contradicting their known cameras, %zu too few inliers for their matches, %zu breaking rotation cycles "
        "(%zu of %zu triplets bad)); verification %.2f s\n",
        num_verified, geometries.size(), num_inliers,
        c.num_rejected_uncalibrated + c.num_rejected_ratio + c.num_rejected_cycles, c.num_rejected_uncalibrated,
        c.num_rejected_ratio, c.num_rejected_cycles, c.num_bad_triplets, c.num_triplets, verify_s);
  }
  Log(1, "mvg-match: wrote %s%s%s%s%s\n", s.out_path.c_str(), s.verify ? ", " : "", s.verify ? s.geometries_path.c_str() : "",
      s.colmap_db_path.empty() ? "" : ", ", s.colmap_db_path.c_str());
  return 0;
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-match");
  SetUpApp(app, "mvg-match", kFooter);
  bool quiet = false, verbose = false;
  Settings s;
  app.add_option("--images", s.images_dir, "Folder of images (any format OpenCV reads, grey or colour)");
  app.add_option("--features", s.features_path,
                 "Keypoints file with 128-byte descriptors (an earlier --mode none run) instead of --images");
  app.add_option("--out", s.out_path, "Keypoints and matches file to write (.bin: binary, else text)");
  AddEnumOption(app, "--mode", &s.mode, kModes,
                "Pairs to match: exhaustive (all), sequential (each image with the next --overlap), pairs "
                "(--pairs FILE), retrieval (each image's --neighbors most similar, docs/retrieval.md), none "
                "(keypoints only)");
  app.add_option("--pairs", s.pairs_path, "Pair list for --mode pairs: NAME1 NAME2 a line (docs/formats.md)");
  app.add_option("--overlap", s.overlap, "--mode sequential: images matched after each, >= 1");
  app.add_option("--neighbors", s.retrieval.num_neighbors,
                 "--mode retrieval: most similar images matched with each (VLAD over the images' own RootSIFT; "
                 "about N x K pairs), >= 1");
  app.add_option("--query-expansion", s.retrieval.query_expansion,
                 "--mode retrieval: rank by each image's vector averaged with its M most similar others' "
                 "(average query expansion; 0: its own), >= 0");
  app.add_option("--out-pairs", s.out_pairs,
                 "Also write the selected pair list (NAME1 NAME2 a line, --pairs reads it); without --out, "
                 "only the list");
  app.add_option("--shards", s.shards,
                 "With --out-pairs: also split the list into N consecutive parts STEM.i-of-N.EXT, each a job "
                 "for --mode pairs; join the outputs with `mvg-match merge`");
  app.add_option("--cameras", s.cameras_path,
                 "COLMAP cameras.txt/.bin: known cameras (one for all images, or camera id = image id); "
                 "verification then estimates E");
  app.add_option("--camera-model", s.camera_model,
                 "Model of the guessed cameras without --cameras (one per image size, focal 1.2 x larger side): " +
                     AllCameraModelNames());
  app.add_flag("--verify", s.verify, "Verify every pair (mvg-essential's geometry) and write --geometries");
  app.add_option("--geometries", s.geometries_path, "Two-view geometries file to write with --verify");
  app.add_option("--colmap-db", s.colmap_db_path, "Also write a COLMAP 3.8 database.db (cameras, images, keypoints, "
                                                  "descriptors, matches, verified geometries)");
  app.add_option("--from-colmap-db", s.from_colmap_db,
                 "Convert this COLMAP database: --out gets its keypoints and matches, --geometries its "
                 "two_view_geometries, --out-cameras its cameras, --colmap-db a copy written by us");
  app.add_option("--out-cameras", s.out_cameras, "With --from-colmap-db: cameras.txt to write");
  // Extraction.
  app.add_option("--max-features", s.sift.max_num_features,
                 "SIFT: keypoint locations kept per image, >= 1: whole scale levels from the coarsest down until "
                 "more than this many (COLMAP's rule)");
  app.add_option("--max-orientations", s.sift.max_num_orientations,
                 "SIFT: orientations kept per keypoint location (COLMAP's max_num_orientations), >= 1");
  app.add_option("--max-image-size", s.sift.max_image_size, "SIFT: larger images are downsized first, >= 16");
  app.add_option("--octaves", s.sift.num_octaves, "SIFT: octaves kept from the upsampled first, >= 1");
  app.add_option("--octave-resolution", s.sift.octave_resolution, "SIFT: levels per octave, in [1, 20]");
  app.add_option("--peak-threshold", s.sift.peak_threshold, "SIFT: DoG peak threshold on [0, 1] intensities, > 0");
  app.add_option("--edge-threshold", s.sift.edge_threshold, "SIFT: edge rejection curvature ratio, > 1");
  app.add_flag("--upright", s.sift.upright, "SIFT: orientation 0 for every keypoint");
  // Matching.
  AddEnumOption(app, "--matcher", &s.matching.matcher, kMatchers,
                "Nearest neighbours by cascade hashing (fast) or brute force (every descriptor pair)");
  app.add_option("--max-ratio", s.matching.max_ratio, "Ratio test: best / second best distance below this, (0, 1]");
  app.add_flag("--no-ratio-test", s.no_ratio_test, "Skip the ratio test");
  app.add_option("--max-distance", s.matching.max_distance, "Largest match distance acos(dot / 512^2), (0, pi/2]");
  app.add_flag("--no-cross-check", s.no_cross_check, "Keep one-way best matches (no mutual check)");
  app.add_option("--max-matches", s.matching.max_num_matches, "Matches kept per pair, >= 1");
  app.add_option("--cascade-candidates", s.matching.cascade_num_candidates,
                 "Cascade hashing: candidates of each query (nearest by Hamming distance) ranked by the exact "
                 "distance, >= 1");
  // Verification.
  CLI::Option* max_error = app.add_option(
      "--max-error-px", s.verification.max_error_px,
      "Verification: inlier threshold in pixels, > 0 (1 with --cameras; without, COLMAP's 4: the guessed cameras have "
      "no distortion, which moves correct matches pixels off their epipolar lines; docs/match.md)");
  max_error->default_str("1 with --cameras, else 4");
  app.add_option("--min-inliers", s.verification.min_num_inliers, "Verification: fewer inliers: no geometry; >= 8");
  app.add_option("--confidence", s.verification.ransac.confidence, "Verification: RANSAC confidence, in (0, 1)");
  app.add_option("--max-trials", s.verification.ransac.max_num_trials, "Verification: RANSAC trial cap, >= 1");
  app.add_flag("--no-refine", s.no_refine, "Verification: skip the Ceres refinement of cam2_from_cam1");
  app.add_option("--min-inlier-ratio", s.consistency.min_inlier_ratio,
                 "Reject a verified pair whose inliers are fewer than this fraction of its matches, [0, 1]");
  app.add_option("--max-cycle-error-deg", s.consistency.max_cycle_error_deg,
                 "Reject verified pairs that break rotation cycles (calibrated) by more than this, > 0");
  app.add_flag("--no-consistency", s.no_consistency, "Keep every verified pair (no consistency rules)");
  app.add_option("--seed", s.seed, "Random seed of the hashing projections and of each pair's RANSAC");
  AddThreadsOption(app, &s.threads, "images extracted and pairs matched in parallel");
  AddVerbosityFlags(app, &quiet, &verbose, "Print per-image results on stderr");
  std::string merge_out, merge_matches;
  std::vector<std::string> merge_shards;
  app.require_subcommand(0, 1);
  app.fallthrough();  // --quiet etc. also after `merge`; set before the subcommand, which copies it.
  CLI::App* merge = app.add_subcommand(
      "merge", "Join the matches (or geometries) files of the shard runs into the file one run over all their "
               "pairs writes, byte for byte (pairs in id order; images identical in every shard)");
  merge->add_option("--out", merge_out, "Merged matches or geometries file (.bin: binary, else text)")->required();
  merge->add_option("--matches", merge_matches,
                    "Geometries shards of runs with --no-consistency: the merged matches file; the consistency "
                    "rules (--min-inlier-ratio, --max-cycle-error-deg, the cameras of --cameras) then run on the "
                    "merged geometries as in a single run");
  merge->add_option("SHARD", merge_shards, "The shard runs' --out (or --geometries) files, in any order")
      ->required();
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    if (merge->parsed()) {
      CheckOptions([&] { s.consistency.Check(); }, {{"min_inlier_ratio", "--min-inlier-ratio"},
                                                    {"max_cycle_error_deg", "--max-cycle-error-deg"}});
      return MergeShards(s, merge_out, merge_matches, merge_shards);
    }
    if (max_error->count() == 0) s.verification.max_error_px = VerificationMaxErrorPx(!s.cameras_path.empty());
    return Run(s);
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
