// mvg-calibrate: camera calibration from chessboard images or from 2D-3D
// correspondence files.
#include <dirent.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lib/calib/calibrate.h"
#include "lib/calib/charuco.h"
#include "lib/calib/chessboard.h"
#include "lib/calib/plots.h"
#include "lib/calib/board_view.h"
#include "lib/calib/target.h"
#include "lib/io/colmap_model.h"
#include "lib/io/image_header.h"
#include "lib/util/atomic_file.h"
#include "lib/util/progress.h"
#include "lib/util/text.h"
#include "lib/util/thread_pool.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

constexpr const char* kDescription =
    "Calibrate a camera from views of a known target. From images: detects a chessboard or a "
    "ChArUco board in every image of --images (views without a complete chessboard, or with "
    "fewer than 4 ChArUco corners not on one line, are reported and skipped; a ChArUco board "
    "may be partly out of view), or a ChArUco cube, three perpendicular boards (views with "
    "fewer than 6 corners not on one plane are skipped). Planar targets (all Z = 0) are "
    "initialized by Zhang's method, 3D targets (the cube, or a correspondence file's) by DLT "
    "resectioning. Then Levenberg-Marquardt over all intrinsics of the chosen "
    "COLMAP camera model and all target poses, rejecting single outlying corners. Writes the "
    "camera as COLMAP cameras.txt, a JSON report, and optionally residual and distortion plots.";

constexpr const char* kFooter = R"(Examples:
  mvg-calibrate --images calib/ --board chessboard:9x6:0.025 --camera-model OPENCV \
      --out cameras.txt --report report.json --plots plots/
  mvg-calibrate --images fisheye/ --board charuco:12x9:0.03:0.021:DICT_5X5_250 --camera-model OPENCV_FISHEYE \
      --out cameras.txt
  mvg-calibrate --images cube/ --board charuco-cube:8x6:0.04:0.028 --camera-model OPENCV --out cameras.txt
  mvg-calibrate --correspondences corners.txt --image-size 1280x960 --camera-model PINHOLE --out cameras.txt
  mvg-render --scene builtin:chessboard --board chessboard:12x9:0.025 --image-size 1280x960 \
      --camera-model OPENCV --camera-params 1000,1000,640,480,-0.2,0.05,0,0 --out synth/ &&
  mvg-calibrate --images synth/images --board chessboard:12x9:0.025 --out cameras.txt \
      --compare synth/gt/cameras.txt

Boards: chessboard:COLSxROWS:SQUARE counts INNER corners (OpenCV's patternSize);
charuco:COLSxROWS:SQUARE:MARKER[:DICT] counts SQUARES (cv::aruco::CharucoBoard::create's
squaresX, squaresY; (COLS-1)x(ROWS-1) inner corners), MARKER the marker side, DICT an OpenCV
predefined dictionary (default DICT_5X5_250). charuco-cube:COLSxROWS:SQUARE:MARKER[:DICT] is
three such boards on the faces z=0, x=0, y=0 of the inside of a cube's corner, with marker ids
offset by COLS*ROWS/2 per face (mvg-render --scene builtin:charuco-cube draws it). Sides in
metres. See docs/calibrate.md.

Correspondence file: one "VIEW X Y Z x y" a line (target point in metres, pixel in COLMAP's
convention: top-left corner (0,0), first pixel centre (0.5,0.5)); '#' starts a comment.
Exit status: 0 on success, 1 on bad input or a failed calibration, 2 on bad usage.)";

struct Input {
  std::vector<CalibrationView> views;
  // Per view, the board's corner id of each point (chessboard: 0, 1, ...;
  // ChArUco: the detected ids; correspondence files: the line order).
  std::vector<std::vector<int>> corner_ids;
  std::vector<std::pair<std::string, std::string>> skipped;  // name, reason
  uint64_t width = 0, height = 0;
};

bool HasImageExtension(const std::string& name) {
  const size_t dot = name.find_last_of('.');
  if (dot == std::string::npos) return false;
  std::string ext = name.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == "png" || ext == "jpg" || ext == "jpeg" || ext == "tif" || ext == "tiff" || ext == "bmp" ||
         ext == "pgm" || ext == "ppm";
}

std::vector<std::string> ListImages(const std::string& dir) {
  RequireDir(dir, "--images folder");
  std::vector<std::string> names;
  DIR* handle = opendir(dir.c_str());
  if (!handle) throw ToolError("cannot read folder " + dir);
  while (const dirent* entry = readdir(handle)) {
    const std::string name = entry->d_name;
    if (HasImageExtension(name) && IsFile(dir + "/" + name)) names.push_back(name);
  }
  closedir(handle);
  std::sort(names.begin(), names.end());
  if (names.empty()) throw ToolError("no images (png, jpg, tif, bmp, pgm, ppm) in " + dir);
  return names;
}

Input DetectInImages(const std::string& dir, const BoardSpec& board, int num_threads) {
  const std::vector<std::string> names = ListImages(dir);
  struct Slot {
    std::string too_large;  // why the image is not decoded (CheckImagePixels)
    bool read = false;
    int width = 0, height = 0;
    BoardView view;
  };
  const std::vector<Eigen::Vector3d> target = board.CornerPoints();
  std::vector<Slot> slots(names.size());
  const bool cube = board.kind == BoardSpec::Kind::kCharucoCube;
  const bool charuco = board.kind == BoardSpec::Kind::kCharuco || cube;
  Progress progress(cube ? "detecting ChArUco cubes" : charuco ? "detecting ChArUco boards" : "detecting chessboards",
                    names.size());
  // Each image is its own job and lands in its own slot: the result does not
  // depend on the number of threads.
  ParallelFor(
      names.size(), num_threads,
      [&](size_t i) {
        Slot& slot = slots[i];
        slot.too_large = CheckImagePixels(dir + "/" + names[i]);
        if (!slot.too_large.empty()) return;
        const cv::Mat image = cv::imread(dir + "/" + names[i], cv::IMREAD_GRAYSCALE);
        if (image.empty()) return;
        slot.read = true;
        slot.width = image.cols;
        slot.height = image.rows;
        slot.view = DetectBoardView(image, board);
      },
      [&](size_t done) { progress.Update(done); });
  Input input;
  for (size_t i = 0; i < names.size(); ++i) {
    const Slot& slot = slots[i];
    if (!slot.too_large.empty()) throw ToolError(slot.too_large);
    if (!slot.read) throw ToolError("cannot read image " + dir + "/" + names[i]);
    if (input.width == 0) {
      input.width = slot.width;
      input.height = slot.height;
    } else if (uint64_t(slot.width) != input.width || uint64_t(slot.height) != input.height) {
      throw ToolError("image " + dir + "/" + names[i] + " is " + std::to_string(slot.width) + "x" +
                      std::to_string(slot.height) + ", the others " + std::to_string(input.width) + "x" +
                      std::to_string(input.height));
    }
    if (!slot.view.found) {
      input.skipped.push_back({names[i], slot.view.reason});
      continue;
    }
    CalibrationView view{names[i], slot.view.corners_px, {}};
    for (int id : slot.view.corner_ids) view.target_points.push_back(target[id]);
    input.views.push_back(std::move(view));
    input.corner_ids.push_back(slot.view.corner_ids);
  }
  return input;
}

Input ReadCorrespondences(const std::string& path, uint64_t width, uint64_t height) {
  RequireFile(path, "--correspondences file");
  Input input;
  input.width = width;
  input.height = height;
  std::map<std::string, size_t> index;
  try {
    TextReader reader(path);
    std::vector<std::string> tokens;
    while (reader.NextTokens(&tokens)) {
      if (tokens.size() != 6) reader.Fail("expected VIEW X Y Z x y, got " + std::to_string(tokens.size()) + " fields");
      auto it = index.find(tokens[0]);
      if (it == index.end()) {
        it = index.emplace(tokens[0], input.views.size()).first;
        input.views.push_back({tokens[0], {}, {}});
      }
      CalibrationView& view = input.views[it->second];
      view.target_points.emplace_back(reader.ToDouble(tokens[1], "X"), reader.ToDouble(tokens[2], "Y"),
                                      reader.ToDouble(tokens[3], "Z"));
      const double x = reader.ToDouble(tokens[4], "x"), y = reader.ToDouble(tokens[5], "y");
      // Corners outside the image cannot have been detected in it: they pull
      // the principal point off the image (5320 in a 640-wide one, #16).
      if (!(x >= 0 && x <= static_cast<double>(width) && y >= 0 && y <= static_cast<double>(height))) {
        reader.Fail("corner " + tokens[4] + " " + tokens[5] + " is outside the " + std::to_string(width) + "x" +
                    std::to_string(height) + " image (--image-size)");
      }
      view.points2D_px.emplace_back(x, y);
    }
  } catch (const ParseError& e) {
    throw ToolError(e.what());
  }
  if (input.views.empty()) throw ToolError(path + ": no correspondences");
  for (const CalibrationView& view : input.views) {
    input.corner_ids.emplace_back(view.points2D_px.size());
    for (size_t k = 0; k < view.points2D_px.size(); ++k) input.corner_ids.back()[k] = static_cast<int>(k);
  }
  return input;
}

std::vector<std::string> ParamNames(CameraModelId model_id) {
  std::vector<std::string> names;
  std::string info = ParamsInfoOfModel(model_id);
  size_t start = 0;
  while (start < info.size()) {
    size_t end = info.find(", ", start);
    if (end == std::string::npos) end = info.size();
    names.push_back(info.substr(start, end - start));
    start = end + 2;
  }
  return names;
}

nlohmann::json Report(const Input& input, const CalibrationResult& result, const CalibrationOptions& options) {
  nlohmann::json report;
  report["tool"] = "mvg-calibrate";
  report["version"] = MVG_VERSION;
  report["command"] = CommandLine();
  report["model"] = result.camera.ModelName();
  report["width"] = result.camera.width;
  report["height"] = result.camera.height;
  report["param_names"] = ParamNames(result.camera.model_id);
  report["params"] = result.camera.params;
  // Uncertainties carry a few digits; Ceres' covariance is not bit-stable
  // from run to run in its last ones, and the report must be.
  std::vector<double> stddevs;
  for (double s : result.param_stddevs) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.6g", s);
    stddevs.push_back(std::strtod(text, nullptr));
  }
  report["param_stddevs"] = stddevs;
  report["rms_px"] = result.rms_px;
  report["initial_rms_px"] = result.initial_rms_px;
  report["initialization"] = result.initialization;
  report["iterations"] = result.num_iterations;
  report["num_views"] = input.views.size();
  report["num_inliers"] = result.num_inliers;
  report["fixed"] = {{"aspect_ratio", options.fix_aspect_ratio},
                     {"tangential_zero", options.zero_tangential},
                     {"principal_point", options.fix_principal_point}};
  nlohmann::json views = nlohmann::json::array();
  for (size_t v = 0; v < input.views.size(); ++v) {
    const Rigid3d& pose = result.cams_from_target[v];
    size_t rejected = 0;
    for (char inlier : result.inlier_masks[v]) rejected += !inlier;
    views.push_back({{"name", input.views[v].name},
                     {"rms_px", result.view_rms_px[v]},
                     {"num_corners", input.views[v].points2D_px.size()},
                     {"corner_ids", input.corner_ids[v]},
                     {"num_rejected", rejected},
                     {"cam_from_target",
                      {{"qw", pose.rotation.w()}, {"qx", pose.rotation.x()}, {"qy", pose.rotation.y()},
                       {"qz", pose.rotation.z()}, {"tx", pose.translation.x()}, {"ty", pose.translation.y()},
                       {"tz", pose.translation.z()}}}});
  }
  report["views"] = views;
  nlohmann::json rejected = nlohmann::json::array();
  for (const RejectedCorner& corner : result.rejected) {
    rejected.push_back({{"view", input.views[corner.view].name}, {"corner", input.corner_ids[corner.view][corner.index]},
                        {"residual_px", corner.residual_px}});
  }
  report["rejected"] = rejected;
  nlohmann::json skipped = nlohmann::json::array();
  for (const auto& [name, reason] : input.skipped) skipped.push_back({{"name", name}, {"reason", reason}});
  report["skipped_views"] = skipped;
  return report;
}

void PrintSummary(const Input& input, const CalibrationResult& result) {
  if (Verbosity() < 1) return;
  const std::vector<std::string> names = ParamNames(result.camera.model_id);
  std::fprintf(stderr, "%s %llux%llu, %zu views, %zu corners (%zu rejected), initialized by %s\n",
               result.camera.ModelName().c_str(), (unsigned long long)result.camera.width,
               (unsigned long long)result.camera.height, input.views.size(),
               result.num_inliers + result.rejected.size(), result.rejected.size(), result.initialization.c_str());
  for (size_t i = 0; i < names.size(); ++i) {
    std::fprintf(stderr, "  %-3s = %14.6f  +- %.6f\n", names[i].c_str(), result.camera.params[i],
                 result.param_stddevs[i]);
  }
  std::fprintf(stderr, "RMS reprojection error %.4f px (initial %.4f px), %d iterations\n", result.rms_px,
               result.initial_rms_px, result.num_iterations);
  if (Verbosity() >= 2) {
    for (size_t v = 0; v < input.views.size(); ++v) {
      std::fprintf(stderr, "  view %-30s RMS %.4f px\n", input.views[v].name.c_str(), result.view_rms_px[v]);
    }
  }
  for (const RejectedCorner& corner : result.rejected) {
    std::fprintf(stderr, "  rejected corner %d of %s (residual %.3f px)\n", input.corner_ids[corner.view][corner.index],
                 input.views[corner.view].name.c_str(), corner.residual_px);
  }
  for (const auto& [name, reason] : input.skipped) std::fprintf(stderr, "  skipped %s: %s\n", name.c_str(), reason.c_str());
}

// Errors of `camera` against a known camera: per parameter, focal length in
// percent, principal point in pixels, and the largest projection difference
// over the image (16 px grid), literal and up to the implied rotation
// (MaxProjectionDifferencePx).
nlohmann::json Compare(const std::string& path, const Camera& camera) {
  std::map<camera_t, Camera> cameras;
  std::string error;
  if (!ReadColmapCameras(path, &cameras, &error)) throw ToolError("--compare: " + error);
  const Camera& truth = cameras.begin()->second;
  if (truth.model_id != camera.model_id || truth.width != camera.width || truth.height != camera.height) {
    throw ToolError("--compare: " + path + " holds a " + truth.ModelName() + " " + std::to_string(truth.width) + "x" +
                    std::to_string(truth.height) + " camera, the result is " + camera.ModelName() + " " +
                    std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  std::vector<double> param_errors;
  for (size_t i = 0; i < camera.params.size(); ++i) param_errors.push_back(camera.params[i] - truth.params[i]);
  const double focal_error_percent = 100 * (camera.MeanFocalLength() / truth.MeanFocalLength() - 1);
  const Eigen::Vector2d pp_error(camera.PrincipalPointX() - truth.PrincipalPointX(),
                                 camera.PrincipalPointY() - truth.PrincipalPointY());
  const double fitted = MaxProjectionDifferencePx(truth, camera, 16, true);
  const double literal = MaxProjectionDifferencePx(truth, camera, 16, false);
  Log(1, "against %s: focal %+.4f%%, principal point (%+.3f, %+.3f) px, max projection difference %.4f px "
         "(up to rotation), %.4f px (literal)\n",
      path.c_str(), focal_error_percent, pp_error.x(), pp_error.y(), fitted, literal);
  return {{"against", path},
          {"param_errors", param_errors},
          {"focal_error_percent", focal_error_percent},
          {"principal_point_error_px", {pp_error.x(), pp_error.y()}},
          {"max_projection_difference_px", fitted},
          {"max_projection_difference_literal_px", literal}};
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-calibrate");
  SetUpApp(app, "mvg-calibrate", kFooter);
  CalibrationOptions options;
  std::string images_dir, board_text, correspondences, image_size, camera_model = CameraModelName(options.model_id),
      out, report_path, plots_dir, compare_path;
  int threads = 0, camera_id = 1;
  bool quiet = false, verbose = false;
  auto* images_opt = app.add_option("--images", images_dir, "Folder of calibration images (sorted by name)");
  app.add_option("--board", board_text,
                 "Target (needed with --images): chessboard:COLSxROWS:SQUARE, COLS and ROWS counting inner "
                 "corners as OpenCV's patternSize; or charuco:COLSxROWS:SQUARE:MARKER[:DICT], COLS and ROWS "
                 "counting squares as cv::aruco::CharucoBoard::create, DICT default DICT_5X5_250; or "
                 "charuco-cube:COLSxROWS:SQUARE:MARKER[:DICT], three such faces (docs/calibrate.md); sides in metres");
  auto* corr_opt = app.add_option("--correspondences", correspondences,
                                  "Text file of VIEW X Y Z x y lines, instead of --images")
                       ->excludes(images_opt);
  app.add_option("--image-size", image_size, "WxH of the images (needed with --correspondences)");
  app.add_option("--camera-model", camera_model, "Camera model to fit: " + AllCameraModelNames());
  app.add_option("--out", out, "Output cameras.txt (COLMAP text)")->required();
  app.add_option("--report", report_path, "Output JSON report: params and standard deviations, RMS, "
                                          "per-view RMS and target poses, rejected corners, skipped views");
  app.add_option("--plots", plots_dir, "Folder for residuals.png and distortion.png (created if missing)");
  app.add_option("--compare", compare_path,
                 "A known camera (COLMAP cameras file, first camera) to compare the result with: parameter "
                 "errors and projection difference over the image, on stderr and in the report");
  app.add_option("--camera-id", camera_id, "CAMERA_ID written to cameras.txt")->check(AtLeast(1));
  app.add_flag("--fix-aspect-ratio", options.fix_aspect_ratio, "Square pixels: fy = fx (two-focal models)");
  app.add_flag("--zero-tangential", options.zero_tangential, "Fix p1 = p2 = 0 (OPENCV, FULL_OPENCV)");
  app.add_flag("--fix-principal-point", options.fix_principal_point, "Fix cx, cy at the image centre");
  app.add_option("--max-error-px", options.outlier_threshold_px,
                 "Reject corners with a larger residual, in pixels; 0 = from the data: max(" +
                     FormatDouble(options.min_outlier_threshold_px) + ", 5 sigma)")
      ->check(AtLeast(0));
  app.add_option("--outlier-rounds", options.max_outlier_rounds, "Rounds of outlier rejection")
      ->check(AtLeast(0));
  AddThreadsOption(app, &threads, "images searched for the target in parallel");
  AddVerbosityFlags(app, &quiet, &verbose, "Also print per-view RMS");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    const auto model_id = CameraModelIdFromName(camera_model);
    if (!model_id) throw ToolError("--camera-model: unknown model '" + camera_model + "'", "one of " + AllCameraModelNames());
    options.model_id = *model_id;
    RequireDistinctFiles({{"--correspondences", correspondences}, {"--compare", compare_path}, {"--out", out},
                          {"--report", report_path}});
    const auto start = std::chrono::steady_clock::now();
    Input input;
    if (!corr_opt->empty()) {
      if (image_size.empty()) throw ToolError("--image-size WxH is needed with --correspondences", "e.g. --image-size 1280x960");
      uint64_t w = 0, h = 0;
      ParseImageSize(image_size, "--image-size", &w, &h);
      input = ReadCorrespondences(correspondences, w, h);
    } else {
      if (images_dir.empty()) throw ToolError("give --images DIR --board ... or --correspondences FILE");
      if (board_text.empty()) throw ToolError("--board is needed with --images", "e.g. --board chessboard:9x6:0.025");
      std::string error;
      const auto board = ParseTargetSpec(board_text, &error);
      if (!board) throw ToolError("--board: " + error);
      input = DetectInImages(images_dir, *board, threads);
    }
    const double detection_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    options.width = input.width;
    options.height = input.height;
    CheckOptions([&] { options.Check(); }, {{"outlier_threshold_px", "--max-error-px"},
                                            {"max_outlier_rounds", "--outlier-rounds"},
                                            {"width", "--image-size"},
                                            {"height", "--image-size"}});
    Log(1, "%zu views with a target, %zu skipped (%.2f s)\n", input.views.size(), input.skipped.size(), detection_s);
    CalibrationResult result = Calibrate(input.views, options);
    if (!result.success) {
      for (const auto& [name, reason] : input.skipped) Log(1, "skipped %s: %s\n", name.c_str(), reason.c_str());
      throw ToolError("calibration failed: " + result.error);
    }
    const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    result.camera.camera_id = static_cast<camera_t>(camera_id);
    PrintSummary(input, result);
    std::string error;
    nlohmann::json comparison;
    if (!compare_path.empty()) comparison = Compare(compare_path, result.camera);
    if (!plots_dir.empty()) {
      EnsureDir(plots_dir);
      if (!WriteResidualPlot(plots_dir + "/residuals.png", input.views, result, &error) ||
          !WriteDistortionPlot(plots_dir + "/distortion.png", result.camera, &error)) {
        throw ToolError(error);
      }
    }
    if (!report_path.empty()) {
      nlohmann::json report = Report(input, result, options);
      if (!comparison.is_null()) report["comparison"] = comparison;
      if (!WriteFileAtomic(report_path, report.dump(2) + "\n", &error)) throw ToolError(error);
    }
    if (!WriteColmapCamerasText({{result.camera.camera_id, result.camera}}, out, &error, WrittenBy("mvg-calibrate"))) {
      throw ToolError(error);
    }
    Log(1, "wrote %s (%.2f s in all, %.2f s calibrating)\n", out.c_str(), total_s, total_s - detection_s);
    return 0;
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
