// mvg-essential: robust two-view geometry (E, F, H, configuration, inliers,
// cam2_from_cam1) for every image pair of a matches file.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "lib/sfm/jobs.h"
#include "lib/util/progress.h"
#include "lib/util/text.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

constexpr const char* kDescription =
    "Verify the matches of every image pair: estimate the essential matrix (calibrated, from undistorted "
    "rays) or the fundamental matrix (uncalibrated) and a homography by LO-RANSAC with MSAC scoring, "
    "classify the pair as COLMAP does (CALIBRATED, UNCALIBRATED, PLANAR, PANORAMIC, WATERMARK, "
    "DEGENERATE), refine cam2_from_cam1 with Ceres, and write per pair E, F, H, the configuration, the "
    "inlier matches, cam2_from_cam1 (|t| = 1) and the number of inliers in front of both cameras. "
    "Pairs without a geometry are written as DEGENERATE with no inliers. Formats: docs/twoview.md.";

constexpr const char* kFooter = R"(Examples:
  mvg-essential --matches matches.txt --cameras cameras.txt --out geometries.txt
  mvg-essential --matches matches.bin --camera-model SIMPLE_PINHOLE --camera-params 800,320,240 \
      --image-size 640x480 --out geometries.bin --method 5pt --max-error-px 2 --threads 2
  mvg-essential --matches matches.txt --out geometries.txt        # no cameras: F and H only

Exit status: 0 on success (also when some pairs have no solution), 1 on bad input, 2 on bad usage.)";

const EnumNames<TwoViewMethod> kMethods = {{"5pt", TwoViewMethod::kFivePoint},
                                           {"8pt", TwoViewMethod::kEightPoint},
                                           {"7pt", TwoViewMethod::kSevenPoint},
                                           {"auto", TwoViewMethod::kAuto}};

int Run(const std::string& matches_path, const std::string& cameras_path, const std::string& camera_model,
        const std::string& camera_params, const std::string& image_size, const std::string& out_path,
        TwoViewGeometryOptions options, int threads, bool no_refine, bool no_watermark) {
  const std::string method = EnumName(kMethods, options.method);
  options.refine = !no_refine;
  options.detect_watermark = !no_watermark;
  CheckOptions([&] { options.Check(); }, {{"max_error_px", "--max-error-px"},
                                          {"min_num_inliers", "--min-inliers"},
                                          {"confidence", "--confidence"},
                                          {"max_num_trials", "--max-trials"}});
  if (camera_model.empty() != camera_params.empty()) {
    throw ToolError("--camera-model and --camera-params go together");
  }
  uint64_t width = 0, height = 0;
  if (!image_size.empty()) {
    if (camera_model.empty()) throw ToolError("--image-size belongs to --camera-model and --camera-params");
    ParseImageSize(image_size, "--image-size", &width, &height);
  }
  RequireFile(matches_path, "matches file");
  RequireDistinctFiles({{"--matches", matches_path}, {"--cameras", cameras_path}, {"--out", out_path}});
  if (!cameras_path.empty()) RequireFile(cameras_path, "cameras file");
  std::optional<Camera> flag_camera;
  if (!camera_model.empty()) flag_camera = CameraFromFlags(camera_model, camera_params, width, height);
  std::string error;
  FeatureMatches features;
  if (!ReadFeatureMatches(matches_path, &features, &error)) throw ToolError(error);
  if (features.pairs.empty()) {
    throw ToolError(matches_path + ": no image pairs to verify (" + std::to_string(features.images.size()) +
                    " image" + (features.images.size() == 1 ? "" : "s") + ")",
                    "mvg-match pairs images only when there are at least two");
  }
  std::map<camera_t, Camera> cameras;
  if (!cameras_path.empty() && !ReadColmapCameras(cameras_path, &cameras, &error)) throw ToolError(error);
  if (flag_camera) {
    for (const auto& [id, image] : features.images) {
      if (cameras.count(image.camera_id) == 0) {
        cameras[image.camera_id] = *flag_camera;
        cameras[image.camera_id].camera_id = image.camera_id;
      }
    }
  }
  for (const auto& [id, camera] : cameras) {
    const std::string problem = camera.Validate();
    if (!problem.empty()) throw ToolError("camera " + std::to_string(id) + ": " + problem);
  }
  size_t num_calibrated_images = 0;
  for (const auto& [id, image] : features.images) num_calibrated_images += cameras.count(image.camera_id);
  if (num_calibrated_images < features.images.size() &&
      (options.method == TwoViewMethod::kFivePoint || options.method == TwoViewMethod::kEightPoint)) {
    throw ToolError("--method " + method + " needs a camera for every image (" +
                        std::to_string(features.images.size() - num_calibrated_images) + " without)",
                    "give --cameras or --camera-model/--camera-params, or use --method auto or 7pt");
  }
  Log(1, "mvg-essential: %zu images (%zu calibrated), %zu pairs, method %s, threshold %g px\n",
      features.images.size(), num_calibrated_images, features.pairs.size(), method.c_str(), options.max_error_px);
  Progress progress("pairs verified", features.pairs.size());
  std::vector<TwoViewStats> stats;
  const std::vector<TwoViewGeometry> geometries =
      VerifyPairs(options, threads, features, cameras, &stats, [&](size_t done) { progress.Update(done); });
  progress.Finish();
  if (!WriteTwoViewGeometries(geometries, out_path, &error, WrittenBy("mvg-essential"))) throw ToolError(error);

  std::map<std::string, size_t> configs;
  size_t total_matches = 0, total_inliers = 0;
  for (size_t p = 0; p < geometries.size(); ++p) {
    const TwoViewGeometry& g = geometries[p];
    ++configs[TwoViewConfigName(g.config)];
    total_matches += features.pairs[p].matches.size();
    total_inliers += g.inlier_matches.size();
    Log(2, "pair (%u, %u): %s, %zu of %zu matches inliers (E %zu, F %zu, H %zu), %u in front, %zu trials\n",
        g.image_id1, g.image_id2, TwoViewConfigName(g.config), g.inlier_matches.size(),
        features.pairs[p].matches.size(), stats[p].num_E_inliers, stats[p].num_F_inliers, stats[p].num_H_inliers,
        g.num_in_front, stats[p].num_trials);
    if (g.config == TwoViewConfig::kDegenerate) {
      Log(1, "pair (%u, %u): no solution (%zu matches)\n", g.image_id1, g.image_id2, features.pairs[p].matches.size());
    }
  }
  std::string summary;
  for (const auto& [name, count] : configs) summary += " " + name + "=" + std::to_string(count);
  Log(1, "mvg-essential: wrote %s: %zu pairs:%s; %zu of %zu matches inliers (%.1f%%)\n", out_path.c_str(),
      geometries.size(), summary.c_str(), total_inliers, total_matches,
      total_matches ? 100.0 * total_inliers / total_matches : 0.0);
  return 0;
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-essential");
  SetUpApp(app, "mvg-essential", kFooter);
  bool quiet = false, verbose = false, no_refine = false, no_watermark = false;
  std::string matches, cameras, camera_model, camera_params, image_size, out;
  TwoViewGeometryOptions options;
  int threads = 0;
  app.add_option("--matches", matches, "Keypoints and matches file (text or binary, docs/twoview.md)")->required();
  app.add_option("--cameras", cameras, "COLMAP cameras.txt/cameras.bin; images whose camera id is not in it use "
                                       "--camera-model/--camera-params, else are uncalibrated");
  app.add_option("--camera-model", camera_model, "COLMAP camera model for images without a camera in --cameras: " +
                                                     AllCameraModelNames());
  app.add_option("--camera-params", camera_params, "That model's params, comma-separated, COLMAP order (e.g. f,cx,cy)");
  app.add_option("--image-size", image_size, "WxH of those images (default: twice the principal point)");
  app.add_option("--out", out, "Two-view geometries file to write (.bin: binary, else text)")->required();
  AddEnumOption(app, "--method", &options.method, kMethods,
                "5pt, 8pt (E, calibrated), 7pt (F, then E if calibrated) or auto (COLMAP: 5-point E, 7-point F and H "
                "together)");
  app.add_option("--max-error-px", options.max_error_px, "Inlier threshold in pixels, > 0");
  app.add_option("--min-inliers", options.min_num_inliers, "Fewer inliers than this: DEGENERATE; >= 8");
  app.add_option("--confidence", options.ransac.confidence, "RANSAC confidence, in (0, 1)");
  app.add_option("--max-trials", options.ransac.max_num_trials, "RANSAC trial cap, >= 1");
  app.add_option("--seed", options.ransac.random_seed, "Random seed; each pair uses a seed mixed from it and the "
                                                       "pair's ids");
  AddThreadsOption(app, &threads, "pairs verified in parallel");
  app.add_flag("--no-refine", no_refine, "Skip the Ceres refinement of cam2_from_cam1");
  app.add_flag("--no-watermark", no_watermark, "Skip watermark detection");
  app.add_flag("--multiple-models", options.multiple_models,
               "Look for further geometries among each pair's remaining matches (e.g. a moving object); two or "
               "more give MULTIPLE with all their inliers (COLMAP's multiple_models)");
  AddVerbosityFlags(app, &quiet, &verbose, "Print per-pair results on stderr");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    return Run(matches, cameras, camera_model, camera_params, image_size, out, options, threads, no_refine,
               no_watermark);
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
