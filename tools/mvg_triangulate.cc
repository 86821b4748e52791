// mvg-triangulate: points3D for a model with known poses from matches
// (like COLMAP's point_triangulator).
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
    "Triangulate points3D for a COLMAP model whose images have known cam_from_world. Matches between model "
    "images (by name) are kept when they satisfy the epipolar constraint of the known poses (or taken from "
    "the inliers of a two-view geometries file), joined into tracks by union-find (a track holding two "
    "keypoints of one image is split), triangulated (DLT, midpoint or optimal), refined with Ceres, and "
    "filtered by reprojection error (worst observations dropped first), cheirality and triangulation angle. "
    "Existing points3D are kept, and continued by new observations that reproject within the threshold "
    "(--clear-points replaces them). Writes a COLMAP model. Formats: docs/twoview.md.";

constexpr const char* kFooter = R"(Examples:
  mvg-triangulate --model sparse/poses_only --matches matches.txt --out sparse/triangulated
  mvg-triangulate --model sparse/0 --matches matches.bin --geometries geometries.txt --out sparse/1 \
      --method optimal --min-tri-angle-deg 2 --max-error-px 2 --threads 2 --format bin

Exit status: 0 on success, 1 on bad input, 2 on bad usage.)";

const EnumNames<TriangulationMethod> kMethods = {{"dlt", TriangulationMethod::kDlt},
                                                 {"midpoint", TriangulationMethod::kMidpoint},
                                                 {"optimal", TriangulationMethod::kOptimal}};

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-triangulate");
  SetUpApp(app, "mvg-triangulate", kFooter);
  bool quiet = false, verbose = false, no_refine = false, no_split = false;
  std::string model, matches, geometries_path, out, format = "txt";
  TriangulateJobOptions options;
  app.add_option("--model", model, "COLMAP model folder with the known poses (its points3D are kept)")->required();
  app.add_option("--matches", matches, "Keypoints and matches file (images matched to the model by name)")->required();
  app.add_option("--geometries", geometries_path, "Use the inlier matches of this two-view geometries file "
                                                  "(mvg-essential output) instead of the epipolar filter");
  app.add_option("--out", out, "Output model folder (created)")->required();
  app.add_option("--format", format, "Output model format, txt or bin")->check(CLI::IsMember({"txt", "bin"}));
  AddEnumOption(app, "--method", &options.triangulation.method, kMethods,
                "dlt, midpoint or optimal (Lindstrom, two views; DLT for longer tracks)");
  app.add_option("--min-tri-angle-deg", options.triangulation.min_tri_angle_deg,
                 "Minimum triangulation angle in degrees, in [0, 180)");
  app.add_option("--max-error-px", options.triangulation.max_reprojection_error_px,
                 "Maximum reprojection error in pixels, > 0");
  app.add_option("--max-epipolar-error-px", options.max_epipolar_error_px,
                 "Sampson error threshold for raw matches in pixels, > 0");
  app.add_option("--min-track-length", options.tracks.min_track_length, "Shorter tracks are dropped; >= 2");
  app.add_flag("--clear-points", options.clear_points, "Remove the model's points3D before triangulating");
  app.add_flag("--no-split", no_split, "Drop conflicting tracks instead of splitting them");
  app.add_flag("--no-refine", no_refine, "Skip the Ceres refinement of each point");
  AddThreadsOption(app, &options.triangulation.num_threads, "tracks triangulated in parallel");
  AddVerbosityFlags(app, &quiet, &verbose, "Print more on stderr");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    options.tracks.split_conflicts = !no_split;
    options.triangulation.refine = !no_refine;
    CheckOptions([&] { options.Check(); }, {{"min_tri_angle_deg", "--min-tri-angle-deg"},
                                            {"max_reprojection_error_px", "--max-error-px"},
                                            {"max_epipolar_error_px", "--max-epipolar-error-px"},
                                            {"min_track_length", "--min-track-length"},
                                            {"num_threads", "--threads"}});
    RequireDir(model, "model folder");
    RequireFile(matches, "matches file");
    if (!geometries_path.empty()) RequireFile(geometries_path, "geometries file");
    if (IsFile(out)) throw ToolError("--out must be a folder: " + out);
    std::string error;
    Reconstruction reconstruction;
    if (!ReadColmapModel(model, &reconstruction, &error)) throw ToolError(error);
    FeatureMatches features;
    if (!ReadFeatureMatches(matches, &features, &error)) throw ToolError(error);
    std::vector<TwoViewGeometry> geometries;
    if (!geometries_path.empty() && !ReadTwoViewGeometries(geometries_path, &geometries, &error)) throw ToolError(error);
    Log(1, "mvg-triangulate: model with %zu images; %zu images and %zu pairs in %s\n", reconstruction.images.size(),
        features.images.size(), features.pairs.size(), matches.c_str());
    TriangulateJobStats stats;
    if (!TriangulateModel(options, features, geometries_path.empty() ? nullptr : &geometries, &reconstruction, &stats,
                          &error)) {
      throw ToolError(error);
    }
    if (stats.num_existing_points > 0) {
      Log(1, "mvg-triangulate: kept %zu points3D of the model, continued with %zu new observations\n",
          stats.num_existing_points, stats.num_continued_observations);
    }
    const auto& t = stats.triangulation;
    Log(1, "mvg-triangulate: %zu pairs, %zu of %zu matches kept; %zu tracks (%zu conflicting components, %zu "
           "matches not followed)\n",
        stats.num_pairs, stats.num_kept_matches, stats.num_matches, stats.tracks.num_tracks,
        stats.tracks.num_conflicting_components, stats.tracks.num_rejected_matches);
    Log(1, "mvg-triangulate: %zu points3D with %zu observations, mean reprojection error %.3f px; rejected: %zu "
           "reprojection, %zu angle, %zu cheirality, %zu failed; %zu observations dropped\n",
        t.num_points, t.num_observations, t.mean_reprojection_error_px, t.num_rejected_reprojection,
        t.num_rejected_angle, t.num_rejected_cheirality, t.num_rejected_failed, t.num_dropped_observations);
    if (t.num_points == 0) Log(1, "mvg-triangulate: no point could be triangulated\n");
    EnsureDir(out);
    if (!WriteColmapModel(reconstruction, out, format == "bin" ? ModelFormat::kBinary : ModelFormat::kText, &error,
                          WrittenBy("mvg-triangulate"))) {
      throw ToolError(error);
    }
    Log(1, "mvg-triangulate: wrote %s\n", out.c_str());
    return 0;
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
