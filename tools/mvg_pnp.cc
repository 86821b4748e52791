// mvg-pnp: absolute pose from 2D-3D correspondences, or registration of new
// images into a COLMAP model from their matches (like COLMAP's
// image_registrator).
#include <dirent.h>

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
    "Estimate cam_from_world of images by LO-RANSAC over a PnP solver on undistorted rays (P3P with EPnP "
    "local optimization, EPnP, or DLT), then Ceres refinement of the pose (and optionally the focal "
    "length) on the pixel reprojection error. Two modes: --correspondences reads 2D-3D correspondences and "
    "writes a poses file; --model with --matches registers the images of the matches file that are not in "
    "the model, using their matches to model images whose keypoints observe points3D, and writes the model "
    "with the registered images added. Images without a solution are reported as no_solution. "
    "Formats: docs/twoview.md.";

constexpr const char* kFooter = R"(Examples:
  mvg-pnp --correspondences corr.txt --cameras cameras.txt --out poses.txt
  mvg-pnp --correspondences corr.bin --cameras cameras.txt --out poses.txt --method epnp --refine-focal
  mvg-pnp --model sparse/0 --matches matches.txt --out sparse/registered --out-poses poses.txt
  mvg-pnp --model sparse/0 --images new_images/ --matches matches.txt --cameras cameras.txt --out sparse/1

Exit status: 0 on success (also when some images have no solution), 1 on bad input, 2 on bad usage.)";

std::set<std::string> ListDir(const std::string& dir) {
  std::set<std::string> names;
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) throw ToolError("cannot read folder " + dir);
  while (dirent* entry = readdir(d)) {
    const std::string name = entry->d_name;
    if (name != "." && name != "..") names.insert(name);
  }
  closedir(d);
  return names;
}

void Summarize(const std::vector<ImagePose>& poses) {
  size_t ok = 0, inliers = 0, total = 0;
  for (const ImagePose& pose : poses) {
    if (pose.success) ++ok;
    inliers += pose.inliers.size();
    total += pose.num_correspondences;
    if (!pose.success) Log(1, "image %s: no solution (%u correspondences)\n", pose.name.c_str(), pose.num_correspondences);
    Log(2, "image %s: %s, %zu of %u inliers\n", pose.name.c_str(), pose.success ? "ok" : "no_solution",
        pose.inliers.size(), pose.num_correspondences);
  }
  Log(1, "mvg-pnp: %zu of %zu images registered; %zu of %zu correspondences inliers\n", ok, poses.size(), inliers,
      total);
}

const EnumNames<PnPMethod> kMethods = {{"p3p", PnPMethod::kP3P}, {"epnp", PnPMethod::kEPnP}, {"dlt", PnPMethod::kDlt}};

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-pnp");
  SetUpApp(app, "mvg-pnp", kFooter);
  bool quiet = false, verbose = false, no_refine = false;
  std::string correspondences, cameras_path, model, images_dir, matches, out, poses_path, format = "txt";
  AbsolutePoseOptions options;
  int threads = 0;
  app.add_option("--correspondences", correspondences, "2D-3D correspondences file (mode 1)");
  app.add_option("--cameras", cameras_path, "COLMAP cameras.txt/.bin (mode 1: required; mode 2: cameras of new "
                                            "images not in the model)");
  app.add_option("--model", model, "COLMAP model folder to register into (mode 2)");
  app.add_option("--matches", matches, "Keypoints and matches file holding the new and the model images (mode 2)");
  app.add_option("--images", images_dir, "Mode 2: register only the images whose file names are in this folder "
                                         "(default: every image of --matches not in the model)");
  app.add_option("--out", out, "Mode 1: poses file; mode 2: output model folder (created)")->required();
  app.add_option("--out-poses", poses_path, "Mode 2: also write the poses file of the attempted images");
  app.add_option("--format", format, "Mode 2: output model format, txt or bin")->check(CLI::IsMember({"txt", "bin"}));
  AddEnumOption(app, "--method", &options.method, kMethods, "p3p (with EPnP local optimization), epnp or dlt");
  app.add_option("--max-error-px", options.max_error_px, "Inlier reprojection threshold in pixels, > 0");
  app.add_option("--min-inliers", options.min_num_inliers, "Fewer inliers: no_solution; >= 3");
  app.add_option("--confidence", options.ransac.confidence, "RANSAC confidence, in (0, 1)");
  app.add_option("--max-trials", options.ransac.max_num_trials, "RANSAC trial cap, >= 1");
  app.add_option("--seed", options.ransac.random_seed, "Random seed; each image uses a seed mixed from it and its id");
  AddThreadsOption(app, &threads, "images registered in parallel");
  app.add_flag("--refine-focal", options.refine_focal_length, "Also refine the focal length(s)");
  app.add_flag("--refine-extra", options.refine_extra_params, "Also refine principal point and distortion");
  app.add_flag("--no-refine", no_refine, "Skip the Ceres refinement");
  AddVerbosityFlags(app, &quiet, &verbose, "Print per-image results on stderr");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    const bool mode_model = !model.empty();
    if (mode_model == !correspondences.empty()) {
      throw ToolError("give either --correspondences (with --cameras) or --model (with --matches)");
    }
    options.refine = !no_refine;
    CheckOptions([&] { options.Check(); }, {{"max_error_px", "--max-error-px"},
                                            {"min_num_inliers", "--min-inliers"},
                                            {"confidence", "--confidence"},
                                            {"max_num_trials", "--max-trials"}});
    RequireDistinctFiles({{"--correspondences", correspondences}, {"--cameras", cameras_path}, {"--matches", matches},
                          {"--out", out}, {"--out-poses", poses_path}});
    std::string error;
    std::map<camera_t, Camera> cameras;
    if (!cameras_path.empty()) {
      RequireFile(cameras_path, "cameras file");
      if (!ReadColmapCameras(cameras_path, &cameras, &error)) throw ToolError(error);
    }
    std::vector<ImagePose> poses;
    if (!mode_model) {
      RequireFile(correspondences, "correspondences file");
      if (cameras_path.empty()) throw ToolError("--correspondences needs --cameras");
      if (!matches.empty() || !images_dir.empty() || !poses_path.empty()) {
        throw ToolError("--matches, --images and --out-poses belong to --model");
      }
      std::vector<ImageCorrespondences> images;
      if (!ReadCorrespondences(correspondences, &images, &error)) throw ToolError(error);
      Log(1, "mvg-pnp: %zu images, method %s, threshold %g px\n", images.size(),
          EnumName(kMethods, options.method).c_str(), options.max_error_px);
      Progress progress("images registered", images.size());
      if (!RegisterCorrespondences(options, threads, images, cameras, &poses, &error,
                                   [&](size_t done) { progress.Update(done); })) {
        throw ToolError(correspondences + ": " + error);
      }
      progress.Finish();
      if (!WritePoses(poses, out, &error, WrittenBy("mvg-pnp"))) throw ToolError(error);
      Summarize(poses);
      Log(1, "mvg-pnp: wrote %s\n", out.c_str());
      return 0;
    }
    RequireDir(model, "model folder");
    if (matches.empty()) throw ToolError("--model needs --matches");
    RequireFile(matches, "matches file");
    if (IsFile(out)) throw ToolError("--out must be a folder in --model mode: " + out);
    std::set<std::string> only;
    if (!images_dir.empty()) {
      RequireDir(images_dir, "images folder");
      only = ListDir(images_dir);
      if (only.empty()) throw ToolError("images folder is empty: " + images_dir);
    }
    Reconstruction reconstruction;
    if (!ReadColmapModel(model, &reconstruction, &error)) throw ToolError(error);
    FeatureMatches features;
    if (!ReadFeatureMatches(matches, &features, &error)) throw ToolError(error);
    RequireSharedImageNames(reconstruction, features, model, matches);
    Log(1, "mvg-pnp: model with %zu images, %zu points3D; %zu images in %s\n", reconstruction.images.size(),
        reconstruction.points3D.size(), features.images.size(), matches.c_str());
    if (!RegisterImagesIntoModel(options, threads, features, cameras, only, &reconstruction, &poses, &error)) {
      throw ToolError(error);
    }
    if (poses.empty()) Log(1, "mvg-pnp: no new image to register\n");
    Summarize(poses);
    EnsureDir(out);
    if (!WriteColmapModel(reconstruction, out, format == "bin" ? ModelFormat::kBinary : ModelFormat::kText, &error,
                          WrittenBy("mvg-pnp"))) {
      throw ToolError(error);
    }
    if (!poses_path.empty() && !WritePoses(poses, poses_path, &error, WrittenBy("mvg-pnp"))) throw ToolError(error);
    Log(1, "mvg-pnp: wrote %s (%zu images, %zu points3D)\n", out.c_str(), reconstruction.images.size(),
        reconstruction.points3D.size());
    return 0;
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
