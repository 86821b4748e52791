// mvg-eval: how good a reconstruction or a set of matches is, against a
// reference model or the rendering rig's ground truth (docs/eval.md).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "lib/eval/match_scoring.h"
#include "lib/eval/model_comparison.h"
#include "lib/eval/plots.h"
#include "lib/io/colmap_database.h"
#include "lib/io/colmap_model.h"
#include "lib/util/atomic_file.h"
#include "lib/util/progress.h"
#include "lib/util/thread_pool.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

constexpr const char* kDescription =
    "Evaluate reconstructions and matches. 'models' compares a reconstruction (a COLMAP model folder) with a "
    "reference model by image name: robust similarity alignment on the camera centres, per-image rotation and "
    "centre errors, relative-pose errors over all image pairs with their AUC, registered fraction, points, "
    "reprojection error and track length, and point accuracy against the true depth when the reference is "
    "the rig's gt/ (mvg-render output). 'matches' scores keypoint matches (an mvg matches file or a COLMAP "
    "database) against the rig's true depth and poses. A table goes to stderr; --json/--csv write files.";

constexpr const char* kFooter = R"(Examples:
  mvg-eval models --model sparse/0 --reference data/orbit/gt --json eval.json --plots plots
  mvg-eval models --model ours/sparse --reference colmap/sparse/0 --align se3 --csv images.csv
  mvg-eval matches --matches matches.bin --gt data/orbit --json matches.json
  mvg-eval matches --colmap-db colmap/database.db --gt data/orbit

Exit status: 0 on success, 1 on bad input (missing or empty model, no common image names, fewer than 3
common images for sim3/se3, images without ground truth), 2 on bad usage.)";


Reconstruction LoadModel(const std::string& dir, const std::string& what) {
  if (!IsDir(dir)) throw ToolError(what + " is not a folder: " + dir, "give a COLMAP sparse model folder");
  if (DetectColmapModelFormat(dir).empty()) {
    throw ToolError(what + " has no COLMAP model (cameras, images, points3D .txt or .bin): " + dir);
  }
  Reconstruction reconstruction;
  std::string error;
  if (!ReadColmapModel(dir, &reconstruction, &error)) throw ToolError(error);
  if (reconstruction.images.empty()) throw ToolError(what + " has no images: " + dir);
  return reconstruction;
}

void WriteText(const std::string& path, const std::string& content) {
  std::string error;
  if (!WriteFileAtomic(path, content, &error)) throw ToolError(error);
}

// --- models -----------------------------------------------------------------

struct ModelsArgs {
  std::string model, reference, align = "sim3", json, csv, plots, gt;
  double max_center_error = 0.05;
  uint64_t seed = 0;
};

nlohmann::json ComparisonJson(const ModelComparison& c, const ModelsArgs& args) {
  nlohmann::json auc = nlohmann::json::object();
  for (size_t i = 0; i < c.auc.size(); ++i) {
    std::ostringstream key;
    key << c.auc_thresholds_deg[i];
    auc[key.str()] = c.auc[i];
  }
  const Sim3d& s = c.reference_from_model;
  nlohmann::json j = {
      {"tool", WrittenBy("mvg-eval")},
      {"model", args.model},
      {"reference", args.reference},
      {"alignment", AlignmentModeName(c.alignment)},
      {"reference_from_model",
       {{"scale", s.scale},
        {"qw", s.rotation.w()}, {"qx", s.rotation.x()}, {"qy", s.rotation.y()}, {"qz", s.rotation.z()},
        {"tx", s.translation.x()}, {"ty", s.translation.y()}, {"tz", s.translation.z()}}},
      {"model_images", c.num_model_images},
      {"reference_images", c.num_reference_images},
      {"registered", c.num_common_images},
      {"registered_fraction", c.registered_fraction},
      {"alignment_inliers", c.num_alignment_inliers},
      {"extent", c.extent},
      {"centers_nearly_collinear", c.centers_nearly_collinear},
      {"median_rotation_error_deg", c.median_rotation_error_deg},
      {"mean_rotation_error_deg", c.mean_rotation_error_deg},
      {"max_rotation_error_deg", c.max_rotation_error_deg},
      {"median_center_error", c.median_center_error},
      {"mean_center_error", c.mean_center_error},
      {"max_center_error", c.max_center_error},
      {"median_center_error_relative", c.median_center_error_relative},
      {"pairs", c.num_pairs},
      {"median_relative_rotation_error_deg", c.median_relative_rotation_error_deg},
      {"median_relative_translation_error_deg", c.median_relative_translation_error_deg},
      {"auc", auc},
      {"points3D", c.num_points3D},
      {"mean_reprojection_error_px", c.mean_reprojection_error_px},
      {"mean_track_length", c.mean_track_length},
  };
  if (c.point_accuracy) {
    const PointAccuracy& p = *c.point_accuracy;
    nlohmann::json within = nlohmann::json::object();
    for (size_t i = 0; i < p.thresholds.size(); ++i) {
      std::ostringstream key;
      key << p.thresholds[i];
      within[key.str()] = p.fraction_within[i];
    }
    j["point_accuracy"] = {{"points", p.num_points},
                           {"surface_extent", p.extent},
                           {"median_error", p.median_error},
                           {"fraction_within", within}};
  }
  nlohmann::json images = nlohmann::json::array();
  for (const ImageComparison& image : c.images) {
    images.push_back({{"name", image.name},
                      {"model_image_id", image.model_image_id},
                      {"reference_image_id", image.reference_image_id},
                      {"rotation_error_deg", image.rotation_error_deg},
                      {"center_error", image.center_error},
                      {"center_error_relative", image.center_error_relative},
                      {"alignment_inlier", image.alignment_inlier}});
  }
  j["images"] = images;
  return j;
}

std::string ComparisonCsv(const ModelComparison& c) {
  std::string csv = "# " + WrittenBy("mvg-eval") + "\n";
  csv += "name,reference_image_id,model_image_id,rotation_error_deg,center_error,center_error_relative,"
         "alignment_inlier\n";
  char line[512];
  for (const ImageComparison& image : c.images) {
    std::snprintf(line, sizeof(line), "%s,%u,%u,%.17g,%.17g,%.17g,%d\n", image.name.c_str(), image.reference_image_id,
                  image.model_image_id, image.rotation_error_deg, image.center_error, image.center_error_relative,
                  image.alignment_inlier ? 1 : 0);
    csv += line;
  }
  return csv;
}

void PrintComparison(const ModelComparison& c) {
  Log(1, "%-34s %s\n", "alignment", AlignmentModeName(c.alignment));
  Log(1, "%-34s %zu / %zu (%.1f%%), %zu in the alignment\n", "registered (common) images", c.num_common_images,
      c.num_reference_images, 100 * c.registered_fraction, c.num_alignment_inliers);
  Log(1, "%-34s %.6g\n", "extent (reference centres)", c.extent);
  Log(1, "%-34s %.4f / %.4f / %.4f\n", "rotation error deg (med/mean/max)", c.median_rotation_error_deg,
      c.mean_rotation_error_deg, c.max_rotation_error_deg);
  Log(1, "%-34s %.6g / %.6g / %.6g (median %.4f%% of extent)\n", "centre error (med/mean/max)",
      c.median_center_error, c.mean_center_error, c.max_center_error, 100 * c.median_center_error_relative);
  Log(1, "%-34s %zu, median rotation %.4f deg, translation %.4f deg\n", "relative poses (pairs)", c.num_pairs,
      c.median_relative_rotation_error_deg, c.median_relative_translation_error_deg);
  std::string auc;
  for (size_t i = 0; i < c.auc.size(); ++i) {
    char item[64];
    std::snprintf(item, sizeof(item), "%s@%g: %.4f", i ? ", " : "", c.auc_thresholds_deg[i], c.auc[i]);
    auc += item;
  }
  Log(1, "%-34s %s\n", "AUC", auc.c_str());
  Log(1, "%-34s %zu, mean reprojection %.4f px, mean track length %.3f\n", "model points3D", c.num_points3D,
      c.mean_reprojection_error_px, c.mean_track_length);
  if (c.point_accuracy) {
    const PointAccuracy& p = *c.point_accuracy;
    std::string within;
    for (size_t i = 0; i < p.thresholds.size(); ++i) {
      char item[96];
      std::snprintf(item, sizeof(item), "%s%.1f%% within %g%%", i ? ", " : "", 100 * p.fraction_within[i],
                    100 * p.thresholds[i]);
      within += item;
    }
    Log(1, "%-34s %zu points, median %.6g, %s of the surface extent %.4g\n", "point accuracy", p.num_points,
        p.median_error, within.c_str(), p.extent);
  }
  Log(2, "%-24s %12s %14s %10s %s\n", "image", "rot err deg", "centre err", "relative", "inlier");
  for (const ImageComparison& image : c.images) {
    Log(2, "%-24s %12.6f %14.6g %10.6f %s\n", image.name.c_str(), image.rotation_error_deg, image.center_error,
        image.center_error_relative, image.alignment_inlier ? "yes" : "no");
  }
}

int Models(const ModelsArgs& args) {
  // An output over an input or over another output (#16: --json
  // gt/images.txt replaced the reference): the models' files are inputs too.
  RequireDistinctFiles({{"--json", args.json}, {"--csv", args.csv}});
  PrepareOutputFile("--json", args.json);
  PrepareOutputFile("--csv", args.csv);
  const std::optional<AlignmentMode> mode = AlignmentModeFromName(args.align);
  const Reconstruction model = LoadModel(args.model, "--model");
  const Reconstruction reference = LoadModel(args.reference, "--reference");
  ModelComparisonOptions options;
  options.alignment = *mode;
  options.max_center_error_relative = args.max_center_error;
  options.seed = args.seed;
  // Point accuracy when the reference is a rig's gt/ folder (its parent has depth/), or --gt says where.
  std::string gt_dir = args.gt;
  if (gt_dir.empty()) {
    std::string parent = args.reference;
    while (parent.size() > 1 && parent.back() == '/') parent.pop_back();
    const size_t slash = parent.find_last_of('/');
    parent = slash == std::string::npos ? "." : parent.substr(0, slash);
    if (IsDir(parent + "/depth") && IsDir(parent + "/gt")) gt_dir = parent;
  }
  std::optional<RigTruth> truth;
  if (!gt_dir.empty()) {
    std::vector<std::string> names;
    for (const auto& [id, image] : model.images) names.push_back(image.name);
    RigTruth loaded;
    std::string error;
    if (!ReadRigTruth(gt_dir, names, &loaded, &error)) throw ToolError(error);
    truth = std::move(loaded);
  }
  ModelComparison comparison;
  std::string error;
  if (!CompareModels(model, reference, options, truth ? &*truth : nullptr, &comparison, &error)) {
    throw ToolError(error);
  }
  PrintComparison(comparison);
  if (comparison.centers_nearly_collinear && comparison.alignment != AlignmentMode::kNone) {
    Log(1, "note: the reference camera centres lie nearly on a line: the alignment's rotation about it is taken "
           "from the camera orientations (the median over the images of the angle that aligns each)\n");
  }
  if (!args.json.empty()) WriteText(args.json, ComparisonJson(comparison, args).dump(2) + "\n");
  if (!args.csv.empty()) WriteText(args.csv, ComparisonCsv(comparison));
  if (!args.plots.empty()) {
    EnsureDir(args.plots);
    if (!WriteComparisonPlots(args.plots, model, reference, comparison, &error)) throw ToolError(error);
    Log(1, "plots in %s\n", args.plots.c_str());
  }
  return 0;
}

// --- matches ----------------------------------------------------------------

struct MatchesArgs {
  std::string matches, colmap_db, geometries, gt, json;
  double max_error_px = 2;
  double visibility_tolerance = 0.01;
  int threads = 0;
};

nlohmann::json ScoreJson(const MatchScore& score) {
  nlohmann::json pairs = nlohmann::json::array();
  for (const PairMatchScore& pair : score.pairs) {
    pairs.push_back({{"image_id1", pair.image_id1},
                     {"image_id2", pair.image_id2},
                     {"name1", pair.name1},
                     {"name2", pair.name2},
                     {"matches", pair.num_matches},
                     {"correct", pair.num_correct},
                     {"no_depth", pair.num_no_depth},
                     {"precision", pair.Precision()}});
  }
  return {{"pairs_scored", score.pairs.size()},
          {"matches", score.num_matches},
          {"correct", score.num_correct},
          {"no_depth", score.num_no_depth},
          {"precision", score.Precision()},
          {"median_correct_per_pair", score.MedianCorrectPerPair()},
          {"pairs", pairs}};
}

void PrintScore(const char* label, const MatchScore& score) {
  Log(2, "%-12s %-12s %10s %10s %10s\n", "image1", "image2", "matches", "correct", "precision");
  for (const PairMatchScore& pair : score.pairs) {
    Log(2, "%-12s %-12s %10zu %10zu %9.2f%%\n", pair.name1.c_str(), pair.name2.c_str(), pair.num_matches,
        pair.num_correct, 100 * pair.Precision());
  }
  Log(1, "%-9s %zu pairs, %zu matches, %zu correct (%.2f%%), median %.1f correct per pair, %zu without depth\n",
      label, score.pairs.size(), score.num_matches, score.num_correct, 100 * score.Precision(),
      score.MedianCorrectPerPair(), score.num_no_depth);
}

int Matches(const MatchesArgs& args) {
  if (args.matches.empty() == args.colmap_db.empty()) {
    throw UsageError("give exactly one of --matches FILE and --colmap-db DB");
  }
  RequireDistinctFiles({{"--json", args.json}, {"--matches", args.matches}, {"--geometries", args.geometries},
                        {"--colmap-db", args.colmap_db}});
  PrepareOutputFile("--json", args.json);
  RequireDir(args.gt, "--gt");
  RequireDir(args.gt + "/gt", "--gt's gt/ model folder");
  std::string error;
  FeatureMatches matches;
  std::optional<FeatureMatches> verified;
  if (!args.matches.empty()) {
    RequireFile(args.matches, "--matches");
    if (!ReadFeatureMatches(args.matches, &matches, &error)) throw ToolError(error);
    if (!args.geometries.empty()) {
      RequireFile(args.geometries, "--geometries");
      std::vector<TwoViewGeometry> geometries;
      if (!ReadTwoViewGeometries(args.geometries, &geometries, &error)) throw ToolError(error);
      ColmapDatabase as_database;
      as_database.features.images = matches.images;
      as_database.geometries = std::move(geometries);
      verified = VerifiedMatches(as_database);
    }
  } else {
    RequireFile(args.colmap_db, "--colmap-db");
    ColmapDatabase database;
    if (!ReadColmapDatabase(args.colmap_db, &database, &error)) throw ToolError(error);
    matches = std::move(database.features);
    database.features.images = matches.images;
    verified = VerifiedMatches(database);
  }
  if (matches.images.empty()) throw ToolError("no images in " + (args.matches.empty() ? args.colmap_db : args.matches));
  std::vector<std::string> names;
  for (const auto& [id, image] : matches.images) names.push_back(image.name);
  RigTruth truth;
  if (!ReadRigTruth(args.gt, names, &truth, &error)) throw ToolError(error);
  MatchScoringOptions options;
  options.max_error_px = args.max_error_px;
  options.visibility_tolerance = args.visibility_tolerance;
  const int threads = ResolveNumThreads(args.threads);
  MatchScore score;
  if (!ScoreMatches(matches, truth, options, threads, &score, &error)) throw ToolError(error);
  PrintScore("matches", score);
  nlohmann::json json = {{"tool", WrittenBy("mvg-eval")},
                         {"gt", args.gt},
                         {"max_error_px", options.max_error_px},
                         {"visibility_tolerance", options.visibility_tolerance},
                         {"matches", ScoreJson(score)}};
  if (verified) {
    MatchScore verified_score;
    if (!ScoreMatches(*verified, truth, options, threads, &verified_score, &error)) throw ToolError(error);
    PrintScore("verified", verified_score);
    json["verified"] = ScoreJson(verified_score);
  }
  if (!args.json.empty()) WriteText(args.json, json.dump(2) + "\n");
  return 0;
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-eval");
  app.footer(kFooter);
  app.require_subcommand(1);
  app.fallthrough();
  app.set_version_flag("--version", std::string("mvg-eval ") + MVG_VERSION);
  bool quiet = false, verbose = false;
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors on stderr");
  app.add_flag("-v,--verbose", verbose, "Print more on stderr (per-image and per-pair tables)");

  ModelsArgs models_args;
  CLI::App* models = app.add_subcommand("models", "Compare a reconstruction with a reference model by image name");
  models->add_option("--model", models_args.model, "Reconstruction to evaluate (COLMAP model folder)")->required();
  models->add_option("--reference", models_args.reference,
                     "Reference model folder (the rig's DIR/gt, COLMAP's sparse/0, ...)")
      ->required();
  models->add_option("--align", models_args.align,
                     "Alignment of the model onto the reference: sim3 (Umeyama with scale), se3 (rigid) or none; "
                     "robust by LO-RANSAC on camera centres (default: sim3)")
      ->check(CLI::IsMember({"sim3", "se3", "none"}));
  models->add_option("--max-center-error", models_args.max_center_error,
                     "RANSAC inlier threshold on aligned camera centres, as a fraction of the extent (default: 0.05)")
      ->check(Within(1e-9, 1000));  // 1e308 extents overflowed to an infinite threshold (#16)
  models->add_option("--gt", models_args.gt,
                     "Rig folder (mvg-render --out) for point accuracy against the true depth (default: the "
                     "reference's parent when the reference is its gt/ and depth/ is beside it)");
  models->add_option("--json", models_args.json, "Write the figures and per-image errors as JSON");
  models->add_option("--csv", models_args.csv, "Write per-image errors as CSV");
  models->add_option("--plots", models_args.plots,
                     "Write PNG plots into this folder (created): cumulative rotation and centre errors, AUC "
                     "curve, top-down view of both camera sets after alignment");
  models->add_option("--seed", models_args.seed, "RANSAC seed (default: 0)");

  MatchesArgs matches_args;
  CLI::App* matches = app.add_subcommand("matches", "Score matches against the rig's true depth and poses");
  matches->add_option("--matches", matches_args.matches, "Keypoints and matches file (docs/formats.md)");
  matches->add_option("--geometries", matches_args.geometries,
                      "Two-view geometries of --matches (mvg-essential output): their inliers are scored too");
  matches->add_option("--colmap-db", matches_args.colmap_db,
                      "COLMAP database.db: its matches and its verified inlier matches are scored");
  matches->add_option("--gt", matches_args.gt, "Rig folder (mvg-render --out DIR: gt/ and depth/)")->required();
  matches->add_option("--max-error-px", matches_args.max_error_px,
                      "Largest transfer error of a correct match in pixels (default: 2)")
      ->check(Positive());
  matches->add_option("--visibility-tolerance", matches_args.visibility_tolerance,
                      "Relative depth agreement for 'not occluded' in the second view (default: 0.01)")
      ->check(Within(1e-9, 0.999999));
  matches->add_option("--json", matches_args.json, "Write totals and per-pair scores as JSON");
  AddThreadsOption(*matches, &matches_args.threads, "pairs scored in parallel")->capture_default_str();

  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    if (models->parsed()) return Models(models_args);
    return Matches(matches_args);
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
