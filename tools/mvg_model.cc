// mvg-model: inspect, check and convert sparse models.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "lib/io/bal.h"
#include "lib/io/colmap_model.h"
#include "lib/io/ply.h"
#include "lib/util/atomic_file.h"
#include "lib/util/progress.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

constexpr const char* kDescription =
    "Inspect, check and convert sparse reconstructions. A MODEL is a COLMAP sparse model "
    "folder (cameras, images, points3D as .txt or .bin, detected automatically) or a BAL "
    "problem file (any regular file). Summaries go to stderr, data to stdout or files.";

constexpr const char* kFooter = R"(Examples:
  mvg-model stats sparse/0
  mvg-model stats sparse/0 --json > stats.json
  mvg-model check sparse/0 && echo consistent
  mvg-model convert sparse/0 model_txt --format txt
  mvg-model convert problem-49-7776-pre.txt model_bin --format bin
  mvg-model convert sparse/0 cloud.ply --format ply --ply-cameras

Exit status: 0 on success, 1 on bad input or an inconsistent model (check), 2 on bad usage.)";

Reconstruction LoadModel(const std::string& path, const std::string& input_format) {
  Reconstruction reconstruction;
  std::string error;
  bool ok = false;
  std::string format = input_format;
  if (format == "auto") {
    if (IsDir(path)) {
      format = "colmap";
    } else if (IsFile(path)) {
      format = "bal";
    } else {
      throw ToolError("model does not exist: " + path,
                      "give a COLMAP model folder or a BAL file");
    }
  }
  if (format == "colmap") {
    ok = ReadColmapModel(path, &reconstruction, &error);
  } else {
    ok = ReadBal(path, &reconstruction, &error);
  }
  if (!ok) throw ToolError(error);
  Log(2, "read %s: %zu cameras, %zu images, %zu points3D\n", path.c_str(),
      reconstruction.cameras.size(), reconstruction.images.size(), reconstruction.points3D.size());
  return reconstruction;
}

nlohmann::json StatsToJson(const ReconstructionStats& stats) {
  return {{"cameras", stats.num_cameras},
          {"images", stats.num_images},
          {"registered_images", stats.num_registered_images},
          {"points3D", stats.num_points3D},
          {"observations", stats.num_observations},
          {"mean_track_length", stats.mean_track_length},
          {"mean_observations_per_image", stats.mean_observations_per_image},
          {"mean_reprojection_error_px", stats.mean_reprojection_error_px},
          {"median_reprojection_error_px", stats.median_reprojection_error_px},
          {"mean_stored_error_px", stats.mean_stored_error_px}};
}

// Stats and Convert refuse an inconsistent model with its first problem;
// Check lists them all.
void RequireConsistent(const Reconstruction& reconstruction, const std::string& input) {
  const std::string problem = reconstruction.Validate();
  if (!problem.empty()) {
    throw ToolError(input + ": inconsistent model: " + problem, "run 'mvg-model check " + input + "' for the full list");
  }
}

int Stats(const std::string& input, const std::string& input_format, bool json) {
  const Reconstruction reconstruction = LoadModel(input, input_format);
  RequireConsistent(reconstruction, input);
  const ReconstructionStats stats = reconstruction.ComputeStats();
  if (json) {
    std::printf("%s\n", StatsToJson(stats).dump(2).c_str());
    return 0;
  }
  // The layout of COLMAP's model_analyzer, one "Name: value" a line, on stdout.
  std::printf("Cameras: %zu\n", stats.num_cameras);
  std::printf("Images: %zu\n", stats.num_images);
  std::printf("Registered images: %zu\n", stats.num_registered_images);
  std::printf("Points: %zu\n", stats.num_points3D);
  std::printf("Observations: %zu\n", stats.num_observations);
  std::printf("Mean track length: %.6f\n", stats.mean_track_length);
  std::printf("Mean observations per image: %.6f\n", stats.mean_observations_per_image);
  std::printf("Mean reprojection error: %.6fpx\n", stats.mean_reprojection_error_px);
  std::printf("Median reprojection error: %.6fpx\n", stats.median_reprojection_error_px);
  return 0;
}

int Check(const std::string& input, const std::string& input_format) {
  const Reconstruction reconstruction = LoadModel(input, input_format);
  const std::vector<std::string> problems = reconstruction.Problems();
  for (const std::string& problem : problems) std::fprintf(stderr, "error: %s: %s\n", input.c_str(), problem.c_str());
  if (!problems.empty()) {
    std::fprintf(stderr, "%s: %zu problem%s found\n", input.c_str(), problems.size(),
                 problems.size() == 1 ? "" : "s");
    return 1;
  }
  Log(1, "%s: consistent (%zu cameras, %zu images, %zu points3D, %zu observations)\n",
      input.c_str(), reconstruction.cameras.size(), reconstruction.images.size(),
      reconstruction.points3D.size(), reconstruction.NumObservations());
  return 0;
}

int Convert(const std::string& input, const std::string& input_format, const std::string& output,
            const std::string& format, bool ply_cameras) {
  const Reconstruction reconstruction = LoadModel(input, input_format);
  RequireConsistent(reconstruction, input);
  std::string error;
  bool ok = false;
  if (format == "txt" || format == "bin") {
    if (IsFile(output)) throw ToolError("output must be a folder for --format " + format + ": " + output);
    EnsureDir(output);
    ok = WriteColmapModel(reconstruction, output,
                          format == "txt" ? ModelFormat::kText : ModelFormat::kBinary, &error,
                          WrittenBy("mvg-model"));
  } else if (format == "bal") {
    if (IsDir(output)) throw ToolError("output must be a file for --format bal: " + output);
    ok = WriteBal(reconstruction, output, &error);
  } else {
    if (IsDir(output)) throw ToolError("output must be a file for --format ply: " + output);
    PlyOptions options;
    options.with_cameras = ply_cameras;
    options.comment = WrittenBy("mvg-model");
    ok = WritePly(reconstruction, output, &error, options);
  }
  if (!ok) throw ToolError(error);
  Log(1, "wrote %s (%s): %zu cameras, %zu images, %zu points3D\n", output.c_str(), format.c_str(),
      reconstruction.cameras.size(), reconstruction.images.size(), reconstruction.points3D.size());
  return 0;
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-model");
  SetUpApp(app, "mvg-model", kFooter);  // Before the subcommands, which copy its option defaults.
  app.require_subcommand(1);
  app.fallthrough();  // --quiet etc. work after the subcommand too.
  bool quiet = false, verbose = false;
  AddVerbosityFlags(app, &quiet, &verbose, "Print more on stderr");
  std::string input, output, format = "txt", input_format = "auto";
  bool json = false, ply_cameras = false;
  const auto add_input = [&](CLI::App* sub) {
    sub->add_option("MODEL", input, "COLMAP model folder or BAL file")->required();
    sub->add_option("--input-format", input_format, "How to read MODEL")
        ->check(CLI::IsMember({"auto", "colmap", "bal"}));
  };
  CLI::App* stats = app.add_subcommand(
      "stats", "Print model_analyzer's statistics: cameras, images, points, observations, mean "
               "track length, mean observations per image, reprojection error");
  add_input(stats);
  stats->add_flag("--json", json, "Print the statistics as JSON on stdout");
  CLI::App* check = app.add_subcommand(
      "check", "Check consistency: every track entry refers to an existing image and 2D point "
               "that refers back; exit 1 listing every problem");
  add_input(check);
  CLI::App* convert = app.add_subcommand(
      "convert", "Convert to a COLMAP text or binary model folder, a BAL file, or a PLY point "
                 "cloud with colours");
  add_input(convert);
  convert->add_option("OUT", output, "Output folder (txt, bin; created if missing) or file (bal, ply)")
      ->required();
  convert->add_option("--format", format, "Output format: txt, bin, bal or ply")
      ->check(CLI::IsMember({"txt", "bin", "bal", "ply"}));
  convert->add_flag("--ply-cameras", ply_cameras, "Add camera centres to the PLY as red vertices");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    if (stats->parsed()) return Stats(input, input_format, json);
    if (check->parsed()) return Check(input, input_format);
    return Convert(input, input_format, output, format, ply_cameras);
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
