// mvg-sfm: incremental Structure-from-Motion, verified matches (or a COLMAP
// database) in, COLMAP models DIR/0, DIR/1, ... out (lib/sfm/incremental_mapper.h).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>

#include <filesystem>
#include <fstream>

#include "lib/features/matching.h"
#include "lib/features/pair_selection.h"
#include "lib/features/sift.h"
#include "lib/features/verification_filter.h"
#include "lib/io/colmap_database.h"
#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "lib/io/image_header.h"
#include "lib/sfm/incremental_mapper.h"
#include "lib/sfm/jobs.h"
#include "lib/util/atomic_file.h"
#include "lib/util/progress.h"
#include "lib/util/thread_pool.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

constexpr const char* kDescription =
    "Incremental Structure-from-Motion as COLMAP's mapper does it: choose an initial pair (many verified "
    "inliers, calibrated or planar, a large triangulation angle, surviving bundle adjustment), then repeatedly "
    "register the image that sees most of the model, best spread (visibility pyramid), by P3P LO-RANSAC with "
    "refinement (focal length and distortion while its camera is a guess), triangulate its new tracks and "
    "continue old ones, adjust locally, filter by reprojection error and triangulation angle, and adjust "
    "globally with retriangulation whenever the model grew by a ratio. When no image can be added a new model "
    "is started from the images left. Input: a COLMAP database (--colmap-db: keypoints, verified geometries, "
    "cameras), or an mvg keypoints-and-matches file (--matches) with its two-view geometries (--geometries; "
    "verified here when absent). Cameras: --cameras (known; kept fixed unless --refine-cameras), else one per "
    "--camera-mode with the focal length from EXIF where the image has it, else 1.2 x the larger side. Writes "
    "COLMAP models OUT/0, OUT/1, ... (largest first), all or nothing. docs/sfm.md.";

constexpr const char* kFooter = R"(Examples:
  mvg-sfm --colmap-db lund.db --images lund/images --out sparse
  mvg-sfm --matches matches.bin --geometries geometries.bin --images images --camera-model OPENCV --out sparse \
      --format txt --threads 4 --seed 3 --log sfm.json
  mvg-sfm --matches matches.txt --geometries geometries.txt --cameras gt/cameras.txt --out sparse

Exit status: 0 on success, 1 on bad input or when no model can be built (nothing written), 2 on bad usage.)";

enum class CameraMode { kSingle, kPerFolder, kPerImage };
const EnumNames<CameraMode> kCameraModes = {
    {"single", CameraMode::kSingle}, {"per-folder", CameraMode::kPerFolder}, {"per-image", CameraMode::kPerImage}};

struct Args {
  std::string images, matches, geometries, colmap_db, cameras, out, log, format = "bin", image_size;
  std::string camera_model = "SIMPLE_RADIAL";
  CameraMode camera_mode = CameraMode::kSingle;
  bool refine_cameras = false;
  double default_focal_factor = 1.2;
};

// Cameras for images without a known one: one per mode group, model
// --camera-model, focal length from EXIF (the group's first image) else
// factor x the larger side. Sizes from the image files (--images) or
// --image-size.
void MakeCameras(const Args& args, FeatureMatches* features, std::map<camera_t, Camera>* cameras,
                 std::set<camera_t>* with_prior_focal) {
  const auto model = CameraModelIdFromName(args.camera_model);
  if (!model) throw ToolError("--camera-model: unknown model \"" + args.camera_model + "\"", AllCameraModelNames());
  uint64_t flag_width = 0, flag_height = 0;
  if (!args.image_size.empty()) ParseImageSize(args.image_size, "--image-size", &flag_width, &flag_height);
  std::map<std::string, camera_t> camera_of_group;
  for (auto& [id, image] : features->images) {
    std::string group;
    if (args.camera_mode == CameraMode::kPerImage) group = std::to_string(id);
    if (args.camera_mode == CameraMode::kPerFolder) {
      const size_t slash = image.name.rfind('/');
      group = slash == std::string::npos ? "" : image.name.substr(0, slash);
    }
    ImageHeader header;
    if (!args.images.empty()) {
      std::string error;
      if (!ReadImageHeader(args.images + "/" + image.name, &header, &error)) throw ToolError(error);
    }
    if (flag_width != 0) {
      header.width = flag_width;
      header.height = flag_height;
    }
    if (header.width == 0) {
      throw ToolError("image " + image.name + ": size unknown", "give --images DIR (the image files) or --image-size WxH");
    }
    const std::string key = group + "\n" + std::to_string(header.width) + "x" + std::to_string(header.height);
    auto it = camera_of_group.find(key);
    if (it == camera_of_group.end()) {
      const camera_t camera_id = static_cast<camera_t>(camera_of_group.size() + 1);
      const bool exif = header.exif_focal_length_px > 0;
      const double focal =
          exif ? header.exif_focal_length_px
               : args.default_focal_factor * static_cast<double>(std::max(header.width, header.height));
      (*cameras)[camera_id] = Camera::CreateDefault(camera_id, *model, focal, header.width, header.height);
      if (exif) with_prior_focal->insert(camera_id);
      it = camera_of_group.emplace(key, camera_id).first;
      Log(2, "mvg-sfm: camera %u %s %llux%llu, focal %.1f px (%s)\n", camera_id, args.camera_model.c_str(),
          static_cast<unsigned long long>(header.width), static_cast<unsigned long long>(header.height), focal,
          exif ? "EXIF" : "default");
    }
    image.camera_id = it->second;
  }
}

nlohmann::json LogJson(const MapperResult& result, const FeatureMatches& features, const Args& args, int threads,
                       uint64_t seed) {
  nlohmann::json events = nlohmann::json::array();
  for (const MapperEvent& e : result.events) {
    nlohmann::json j = {{"event", MapperEventName(e.kind)}, {"model", e.model_index},
                        {"num_registered", e.num_registered}, {"num_points3D", e.num_points3D},
                        {"mean_reprojection_error_px", e.mean_reprojection_error_px}, {"time_s", e.time_s}};
    if (e.image_id != kInvalidImageId) j["image"] = features.images.at(e.image_id).name;
    if (e.image_id2 != kInvalidImageId) j["image2"] = features.images.at(e.image_id2).name;
    if (e.kind == MapperEvent::Kind::kRegistered || e.kind == MapperEvent::Kind::kRegistrationFailed ||
        e.kind == MapperEvent::Kind::kInitialPair) {
      j["num_inliers"] = e.num_inliers;
    }
    events.push_back(j);
  }
  nlohmann::json models = nlohmann::json::array();
  for (size_t m = 0; m < result.models.size(); ++m) {
    const ReconstructionStats s = result.models[m].ComputeStats();
    models.push_back({{"folder", args.out + "/" + std::to_string(m)}, {"num_images", s.num_registered_images},
                      {"num_points3D", s.num_points3D}, {"num_observations", s.num_observations},
                      {"mean_track_length", s.mean_track_length},
                      {"mean_reprojection_error_px", s.mean_reprojection_error_px}});
  }
  const MapperTimings& t = result.timings;
  return {{"tool", "mvg-sfm"},
          {"version", MVG_VERSION},
          {"command_line", CommandLine()},
          {"threads", threads},
          {"seed", seed},
          {"num_images", result.num_images},
          {"num_pairs_with_inliers", result.num_pairs_with_inliers},
          {"models", models},
          {"timings_s",
           {{"initial_pair", t.initial_pair_s}, {"next_view", t.next_view_s}, {"registration", t.registration_s},
            {"triangulation", t.triangulation_s}, {"local_ba", t.local_ba_s}, {"global_ba", t.global_ba_s},
            {"filtering", t.filtering_s}, {"mapping_total", t.total_s}}},
          {"events", events}};
}

// Writes the models to OUT/0, OUT/1, ... through the run's output
// transaction (RunTool's): their files are renamed into place together with
// the other outputs when the run succeeds, and nothing is left when it fails.
// What an earlier run left that a reader would take for this run's result is
// removed on that same commit: the other format's files in OUT/m and the
// folders OUT/k beyond the models written.
void WriteModels(const std::vector<Reconstruction>& models, const Args& args) {
  namespace fs = std::filesystem;
  EnsureDir(args.out);
  const ModelFormat format = args.format == "txt" ? ModelFormat::kText : ModelFormat::kBinary;
  const char* other_extension = format == ModelFormat::kText ? ".bin" : ".txt";
  try {
    for (size_t m = 0; m < models.size(); ++m) {
      const fs::path dir = fs::path(args.out) / std::to_string(m);
      fs::create_directories(dir);
      for (const char* name : {"cameras", "images", "points3D"}) {
        const fs::path stale = dir / (std::string(name) + other_extension);
        if (fs::exists(stale)) RemoveOutputOnCommit(stale.string());
      }
      std::string error;
      if (!WriteColmapModel(models[m], dir.string(), format, &error, WrittenBy("mvg-sfm"))) throw ToolError(error);
    }
    for (size_t k = models.size(); fs::is_directory(fs::path(args.out) / std::to_string(k)); ++k) {
      const fs::path stale = fs::path(args.out) / std::to_string(k);
      for (const fs::directory_entry& entry : fs::directory_iterator(stale)) {
        if (entry.is_regular_file()) RemoveOutputOnCommit(entry.path().string());
      }
      RemoveOutputOnCommit(stale.string());  // Empty by then.
    }
  } catch (const fs::filesystem_error& e) {
    throw ToolError(std::string("writing the models: ") + e.what());
  }
}

struct FrontEndTimes {
  double extraction_s = 0, matching_s = 0, verification_s = 0;
};

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// mvg-match's pipeline with its library defaults: SIFT on every image file
// of the folder, exhaustive pairs, cascade-hashing matching.
void ExtractAndMatch(const Args& args, int threads, FeatureMatches* features, FrontEndTimes* times) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<std::string> names = ListImageFiles(args.images);
  if (names.empty()) throw ToolError("--images " + args.images + ": no image files");
  Log(1, "mvg-sfm: extracting features of %zu images\n", names.size());
  Progress progress("images extracted", names.size());
  std::vector<ExtractedImage> extracted =
      ExtractImages(args.images, names, SiftOptions(), threads, [&](size_t done) { progress.Update(done); });
  progress.Finish();
  for (ExtractedImage& image : extracted) {
    if (!image.ok) {
      Log(1, "mvg-sfm: skipped %s: %s\n", image.name.c_str(), image.error.c_str());
      continue;
    }
    features->images[image.keypoints.image_id] = std::move(image.keypoints);
  }
  times->extraction_s = SecondsSince(start);
  const auto match_start = std::chrono::steady_clock::now();
  std::vector<image_t> ids;
  for (const auto& [id, image] : features->images) ids.push_back(id);
  const ImagePairs pairs = ExhaustivePairs(ids);
  Progress matched("pairs matched", pairs.size());
  MatchPairs(MatchingOptions(), pairs, threads, features, [&](size_t done) { matched.Update(done); });
  matched.Finish();
  times->matching_s = SecondsSince(match_start);
}

int Run(const Args& args, IncrementalMapperOptions& options) {
  if (!args.colmap_db.empty() && !args.matches.empty()) {
    throw UsageError("give one of --colmap-db, --matches and --images alone, not --colmap-db and --matches");
  }
  if (args.colmap_db.empty() && args.matches.empty() && args.images.empty()) {
    throw UsageError("nothing to map: give --images DIR (extraction and matching here), --matches FILE or --colmap-db DB");
  }
  // Checked up front even when --cameras makes it unused (#16: -640x480 ran).
  if (!args.image_size.empty()) {
    uint64_t width = 0, height = 0;
    ParseImageSize(args.image_size, "--image-size", &width, &height);
  }
  // The log over an input (#16: --log matches.bin replaced the matches).
  RequireDistinctFiles({{"--log", args.log}, {"--matches", args.matches}, {"--geometries", args.geometries},
                        {"--cameras", args.cameras}, {"--colmap-db", args.colmap_db}});
  const bool front_end = args.colmap_db.empty() && args.matches.empty();
  FrontEndTimes times;
  if (!args.images.empty()) RequireDir(args.images, "images folder");
  if (!args.cameras.empty()) RequireFile(args.cameras, "cameras file");
  if (IsFile(args.out)) throw ToolError("--out must be a folder: " + args.out);
  std::string error;
  FeatureMatches features;
  std::vector<TwoViewGeometry> geometries;
  MapperInput input;
  if (!args.colmap_db.empty()) {
    RequireFile(args.colmap_db, "COLMAP database");
    ColmapDatabase db;
    if (!ReadColmapDatabase(args.colmap_db, &db, &error)) throw ToolError(error);
    features = std::move(db.features);
    features.pairs.clear();
    geometries = std::move(db.geometries);
    input.cameras = db.cameras;
    input.cameras_with_prior_focal_length = db.cameras_with_prior_focal_length;
    if (args.camera_model != "SIMPLE_RADIAL" || !args.image_size.empty()) {
      Log(1, "mvg-sfm: the database's cameras are used (--camera-model and --image-size ignored)\n");
    }
  } else if (front_end) {
    ExtractAndMatch(args, options.num_threads, &features, &times);
  } else {
    RequireFile(args.matches, "matches file");
    if (!ReadFeatureMatches(args.matches, &features, &error)) throw ToolError(error);
  }
  if (!args.cameras.empty()) {
    std::map<camera_t, Camera> known;
    if (!ReadColmapCameras(args.cameras, &known, &error)) throw ToolError(error);
    for (auto& [id, image] : features.images) {
      // Images extracted here have no camera yet: a file with one camera is
      // every image's.
      if (!known.count(image.camera_id) && known.size() == 1 && front_end) image.camera_id = known.begin()->first;
      if (!known.count(image.camera_id)) {
        throw ToolError(args.cameras + ": no camera " + std::to_string(image.camera_id) + " for image " + image.name);
      }
    }
    input.cameras = known;
    for (const auto& [id, camera] : known) {
      input.cameras_with_prior_focal_length.insert(id);
      if (!args.refine_cameras) input.fixed_cameras.insert(id);
    }
  } else if (args.colmap_db.empty()) {
    MakeCameras(args, &features, &input.cameras, &input.cameras_with_prior_focal_length);
  }
  for (const auto& [id, camera] : input.cameras) {
    const std::string problem = camera.Validate();
    if (!problem.empty()) throw ToolError("camera " + std::to_string(id) + ": " + problem);
  }
  if (args.colmap_db.empty()) {
    if (!args.geometries.empty()) {
      RequireFile(args.geometries, "geometries file");
      if (!ReadTwoViewGeometries(args.geometries, &geometries, &error)) throw ToolError(error);
    } else {
      // As mvg-match --verify: E for cameras with a known focal length, F and
      // H otherwise (the mapper re-estimates its initial pair), then the
      // pair consistency rules; mvg-match's threshold when the features were
      // extracted here (1 px with --cameras, 4 px for guessed cameras).
      const auto verify_start = std::chrono::steady_clock::now();
      std::map<camera_t, Camera> calibrated;
      for (camera_t id : input.cameras_with_prior_focal_length) calibrated[id] = input.cameras.at(id);
      Log(1, "mvg-sfm: verifying %zu pairs (%s)\n", features.pairs.size(),
          calibrated.empty() ? "uncalibrated: F and H" : "calibrated: E, F and H");
      Progress progress("pairs verified", features.pairs.size());
      TwoViewGeometryOptions two_view = options.two_view;
      two_view.ransac.random_seed = options.seed;
      if (front_end) two_view.max_error_px = VerificationMaxErrorPx(!args.cameras.empty());
      geometries = VerifyPairs(two_view, options.num_threads, features, calibrated, nullptr,
                               [&](size_t done) { progress.Update(done); });
      progress.Finish();
      if (front_end) RejectInconsistentPairs(PairConsistencyOptions(), features, calibrated, &geometries);
      times.verification_s = SecondsSince(verify_start);
    }
  }
  for (const TwoViewGeometry& g : geometries) {
    for (image_t id : {g.image_id1, g.image_id2}) {
      if (!features.images.count(id)) {
        throw ToolError("geometry of pair (" + std::to_string(g.image_id1) + ", " + std::to_string(g.image_id2) +
                        ") names image " + std::to_string(id) + ", which the matches have not");
      }
    }
    const size_t n1 = features.images.at(g.image_id1).keypoints.size(), n2 = features.images.at(g.image_id2).keypoints.size();
    for (const FeatureMatch& m : g.inlier_matches) {
      if (m.point2D_idx1 >= n1 || m.point2D_idx2 >= n2) {
        throw ToolError("geometry of pair (" + std::to_string(g.image_id1) + ", " + std::to_string(g.image_id2) +
                        ") has an inlier match out of range of the keypoints");
      }
    }
  }
  input.features = &features;
  input.geometries = &geometries;
  Log(1, "mvg-sfm: %zu images, %zu cameras, %zu verified pairs\n", features.images.size(), input.cameras.size(),
      geometries.size());

  MapperResult result;
  const auto on_event = [&](const MapperEvent& e, const Reconstruction&) {
    const char* name = e.image_id != kInvalidImageId ? features.images.at(e.image_id).name.c_str() : "";
    switch (e.kind) {
      case MapperEvent::Kind::kInitialPair:
        Log(1, "[model %d] initial pair %s + %s: %zu inliers, %zu points3D (%.2f s)\n", e.model_index, name,
            features.images.at(e.image_id2).name.c_str(), e.num_inliers, e.num_points3D, e.time_s);
        break;
      case MapperEvent::Kind::kRegistered:
        if (e.image_id2 != kInvalidImageId) {
          Log(1, "[model %d] [%zu/%zu] registered %s from its pair with %s: %zu points3D agree, %zu points3D, "
              "mean error %.3f px (%.2f s)\n", e.model_index, e.num_registered, features.images.size(), name,
              features.images.at(e.image_id2).name.c_str(), e.num_inliers, e.num_points3D,
              e.mean_reprojection_error_px, e.time_s);
          break;
        }
        Log(1, "[model %d] [%zu/%zu] registered %s: %zu inliers, %zu points3D, mean error %.3f px (%.2f s)\n",
            e.model_index, e.num_registered, features.images.size(), name, e.num_inliers, e.num_points3D,
            e.mean_reprojection_error_px, e.time_s);
        break;
      case MapperEvent::Kind::kRegistrationFailed:
        Log(2, "[model %d] %s not registered (%zu inliers)\n", e.model_index, name, e.num_inliers);
        break;
      case MapperEvent::Kind::kGlobalBundle:
        Log(2, "[model %d] global bundle adjustment: %zu images, %zu points3D, mean error %.3f px (%.2f s)\n",
            e.model_index, e.num_registered, e.num_points3D, e.mean_reprojection_error_px, e.time_s);
        break;
      case MapperEvent::Kind::kModelClosed:
        Log(1, "[model %d] closed: %zu images, %zu points3D, mean error %.3f px (%.2f s)\n", e.model_index,
            e.num_registered, e.num_points3D, e.mean_reprojection_error_px, e.time_s);
        break;
      case MapperEvent::Kind::kModelDropped:
        Log(2, "model dropped: %zu images (< %d)\n", e.num_registered, options.min_model_size);
        break;
      case MapperEvent::Kind::kModelSetAside:
        Log(2, "model set aside: %zu images; its images stay free for the initial pairs left\n", e.num_registered);
        break;
    }
  };
  if (front_end) {
    Log(1, "mvg-sfm: extraction %.2f s, matching %.2f s, verification %.2f s\n", times.extraction_s, times.matching_s,
        times.verification_s);
  }
  if (!RunIncrementalMapper(options, input, &result, &error, on_event)) throw ToolError(error);
  WriteModels(result.models, args);
  if (!args.log.empty()) {
    nlohmann::json log = LogJson(result, features, args, options.num_threads, options.seed);
    log["timings_s"]["extraction"] = times.extraction_s;
    log["timings_s"]["matching"] = times.matching_s;
    log["timings_s"]["verification"] = times.verification_s;
    const std::string text = log.dump(2) + "\n";
    if (!WriteFileAtomic(args.log, text, &error)) throw ToolError(error);
  }
  size_t registered = 0;
  for (const Reconstruction& model : result.models) registered += model.images.size();
  const MapperTimings& t = result.timings;
  Log(1, "mvg-sfm: %zu model(s), %zu of %zu images registered; mapping %.2f s (initial pair %.2f, next view %.2f, "
         "registration %.2f, triangulation %.2f, local BA %.2f, global BA %.2f, filtering %.2f)\n",
      result.models.size(), registered, features.images.size(), t.total_s, t.initial_pair_s, t.next_view_s,
      t.registration_s, t.triangulation_s, t.local_ba_s, t.global_ba_s, t.filtering_s);
  for (size_t m = 0; m < result.models.size(); ++m) {
    const ReconstructionStats s = result.models[m].ComputeStats();
    Log(1, "mvg-sfm: %s/%zu: %zu images, %zu points3D, %zu observations, track length %.2f, mean error %.3f px\n",
        args.out.c_str(), m, s.num_registered_images, s.num_points3D, s.num_observations, s.mean_track_length,
        s.mean_reprojection_error_px);
  }
  return 0;
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-sfm");
  SetUpApp(app, "mvg-sfm", kFooter);
  bool quiet = false, verbose = false;
  Args args;
  IncrementalMapperOptions options;
  app.add_option("--images", args.images, "Image folder (image names are relative to it): sizes and EXIF focal "
                                          "lengths of the cameras made here");
  app.add_option("--colmap-db", args.colmap_db, "COLMAP database with keypoints, verified two-view geometries and "
                                                "cameras (feature_extractor + a matcher)");
  app.add_option("--matches", args.matches, "Keypoints and matches file (docs/twoview.md), e.g. from mvg-match");
  app.add_option("--geometries", args.geometries, "Two-view geometries of those matches (mvg-essential); verified "
                                                  "here when absent");
  app.add_option("--cameras", args.cameras, "COLMAP cameras.txt/.bin with a camera for every image's camera id "
                                            "(known: kept fixed unless --refine-cameras)");
  app.add_flag("--refine-cameras", args.refine_cameras, "Refine the --cameras intrinsics in bundle adjustment");
  AddEnumOption(app, "--camera-mode", &args.camera_mode, kCameraModes,
                "Without --cameras: one camera for all images (of one size), one per folder, or one per image");
  app.add_option("--camera-model", args.camera_model, "Camera model of the cameras made here: " + AllCameraModelNames());
  app.add_option("--image-size", args.image_size, "WxH of every image, instead of reading the files' headers");
  app.add_option("--out", args.out, "Output folder: models OUT/0, OUT/1, ... largest first")->required();
  app.add_option("--format", args.format, "Model format, txt or bin")->check(CLI::IsMember({"txt", "bin"}));
  app.add_option("--log", args.log, "JSON log of the run: events (registrations with inliers, points, errors, "
                                    "times), models, stage timings");
  app.add_option("--init-min-inliers", options.init_min_num_inliers, "Initial pair: verified inliers at least, >= 8 "
                                                                     "(halved when no pair qualifies)");
  app.add_option("--init-min-tri-angle-deg", options.init_min_tri_angle_deg,
                 "Initial pair: median triangulation angle at least, degrees (halved when no pair qualifies)");
  app.add_option("--pnp-max-error-px", options.abs_pose.max_error_px, "Registration: PnP inlier threshold, pixels");
  app.add_option("--pnp-min-inliers", options.abs_pose.min_num_inliers, "Registration: PnP inliers at least");
  bool no_pair_registration = false;
  app.add_flag("--no-pair-registration", no_pair_registration,
               "Register images by PnP only (COLMAP's way), not also from a verified pair with a registered image "
               "when they see too few points3D for PnP (docs/sfm.md)");
  app.add_option("--pair-registration-min-inliers", options.two_view_registration_min_inliers,
                 "Registration from a pair: its verified inliers at least, >= 8");
  app.add_option("--max-error-px", options.max_reprojection_error_px,
                 "Observations reprojecting farther are removed (and not triangulated), pixels");
  app.add_option("--min-tri-angle-deg", options.min_tri_angle_deg, "Points seen under a smaller largest angle are "
                                                                   "removed, degrees");
  bool refine_aspect_ratio = false;
  app.add_flag("--refine-aspect-ratio", refine_aspect_ratio,
               "Refine a two-focal camera's fx and fy apart (COLMAP's way), not fy following fx at the ratio it "
               "starts with (square pixels; on an orbit the ratio is nearly unobservable: docs/sfm.md)");
  bool unweighted = false;
  app.add_flag("--no-scale-weights", unweighted,
               "Weigh every observation alike in bundle adjustment (COLMAP's way), not by 1 / its keypoint's scale "
               "(SIFT's localization error grows with the scale; docs/sfm.md)");
  app.add_flag("--ignore-two-view-tracks", options.ignore_two_view_tracks,
               "Start no point from a keypoint matched in one other image only, whose match has no other (COLMAP's "
               "ignore_two_view_tracks)");
  app.add_option("--local-ba-images", options.local_ba_num_images, "Registered images adjusted with each new one");
  app.add_option("--global-ba-ratio", options.global_ba_images_ratio,
                 "Global adjustment when the model grew by this factor, >= 1");
  app.add_option("--min-model-size", options.min_model_size, "Models with fewer images are dropped, >= 2");
  app.add_option("--provisional-model-size", options.provisional_model_size,
                 "A model that stops below this many images (or 0.8 of the images left) is set aside while other "
                 "initial pairs are tried, and kept only if no larger model takes its images; >= 2");
  app.add_option("--seed", options.seed, "Random seed (each RANSAC's seed is mixed from it and the image ids)");
  AddThreadsOption(app, &options.num_threads, "candidate scoring, triangulation and bundle adjustment");
  AddVerbosityFlags(app, &quiet, &verbose, "Print every failed registration, camera and global adjustment");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    options.triangulation.max_reprojection_error_px = options.max_reprojection_error_px;
    options.two_view_registration = !no_pair_registration;
    options.weight_by_keypoint_scale = !unweighted;
    options.refine_cameras.aspect_ratio = refine_aspect_ratio;
    CheckOptions([&] { options.Check(); }, {{"init_min_num_inliers", "--init-min-inliers"},
                                            {"init_min_tri_angle_deg", "--init-min-tri-angle-deg"},
                                            {"max_error_px", "--pnp-max-error-px"},
                                            {"min_num_inliers", "--pnp-min-inliers"},
                                            {"two_view_registration_min_inliers", "--pair-registration-min-inliers"},
                                            {"max_reprojection_error_px", "--max-error-px"},
                                            {"min_tri_angle_deg", "--min-tri-angle-deg"},
                                            {"local_ba_num_images", "--local-ba-images"},
                                            {"global_ba_images_ratio", "--global-ba-ratio"},
                                            {"min_model_size", "--min-model-size"},
                                            {"provisional_model_size", "--provisional-model-size"},
                                            {"num_threads", "--threads"}});
    options.num_threads = ResolveNumThreads(options.num_threads);
    return Run(args, options);
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
