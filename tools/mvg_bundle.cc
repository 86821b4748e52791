// mvg-bundle: bundle adjustment of a COLMAP model or a BAL problem.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "lib/io/bal.h"
#include "lib/io/colmap_model.h"
#include "lib/optim/bundle_adjustment.h"
#include "lib/util/atomic_file.h"
#include "lib/util/progress.h"
#include "lib/util/thread_pool.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

constexpr const char* kDescription =
    "Bundle adjustment: Levenberg-Marquardt (Ceres) over the poses, points and camera parameters of a "
    "sparse model, minimizing the robust sum of squared reprojection errors in pixels. IN is a COLMAP "
    "model folder (txt or bin, detected) or a BAL problem file; OUT is written in the same kind (a "
    "folder in IN's format, or a BAL file in BAL's conventions) unless --format says otherwise. The "
    "gauge is fixed when nothing is (the first image, and its distance to a second one). "
    "A line per iteration and a summary go to stderr, the report to --report as JSON. "
    "A solve that stops at --max-iterations still writes its best model and says so.";

constexpr const char* kFooter = R"(Examples:
  mvg-bundle problem-49-7776-pre.txt problem-49-7776-ba.txt --report ba.json
  mvg-bundle sparse/0 sparse/ba --loss cauchy --loss-scale-px 2 --filter-px 4
  mvg-bundle sparse/0 sparse/ba --refine poses,points --fix-images 1,2
  mvg-bundle sparse/0 sparse/local --local-images 17,18,19
  mvg-bundle sparse/0 sparse/ba --function-tolerance 1e-16   (to the optimum in double precision)
  mvg-bundle sparse/ba eval --max-iterations 0 --report cost.json   (only evaluates the cost)

Exit status: 0 on success (also when the iteration limit stopped the solve), 1 on bad input or a failed
solve (nothing written), 2 on bad usage.)";

// A comma-separated list of unsigned ids.
template <typename Id>
std::set<Id> ParseIds(const std::string& text, const std::string& flag) {
  std::set<Id> ids;
  if (text.empty()) return ids;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long value = std::strtoull(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || errno != 0 || item[0] == '-' ||
        value > std::numeric_limits<Id>::max()) {
      throw ToolError(flag + ": not an id: '" + item + "'", "give ids separated by commas, e.g. 1,2,5");
    }
    ids.insert(static_cast<Id>(value));
  }
  return ids;
}

struct Input {
  Reconstruction reconstruction;
  std::string kind;  // "txt", "bin" or "bal".
};

Input Load(const std::string& path) {
  Input input;
  std::string error;
  bool ok = false;
  if (IsDir(path)) {
    input.kind = DetectColmapModelFormat(path);
    if (input.kind.empty()) {
      throw ToolError("no COLMAP model in folder: " + path, "expected cameras, images, points3D (.txt or .bin)");
    }
    ok = ReadColmapModel(path, &input.reconstruction, &error);
  } else if (IsFile(path)) {
    input.kind = "bal";
    ok = ReadBal(path, &input.reconstruction, &error);
  } else {
    throw ToolError("input does not exist: " + path, "give a COLMAP model folder or a BAL file");
  }
  if (!ok) throw ToolError(error);
  const std::string problem = ValidateForBundleAdjustment(input.reconstruction);
  if (!problem.empty()) throw ToolError(path + ": " + problem);
  return input;
}

// What WriteBal can represent: one focal length, radial distortion only, the
// principal point implicit (BAL measures pixels from it).
void CheckBalWritable(const Reconstruction& reconstruction, const BundleAdjustmentOptions& options) {
  for (const auto& [camera_id, camera] : reconstruction.cameras) {
    const CameraModelId m = camera.model_id;
    const bool ok = m == CameraModelId::kSimplePinhole || m == CameraModelId::kSimpleRadial ||
                    m == CameraModelId::kRadial || (m == CameraModelId::kPinhole && camera.params[0] == camera.params[1]);
    if (!ok) {
      throw ToolError("camera " + std::to_string(camera_id) + " (" + camera.ModelName() + ") cannot be written as BAL",
                      "write a COLMAP model instead (--format txt or bin)");
    }
    if (m == CameraModelId::kPinhole && options.RefinementOf(camera_id).focal_length) {
      throw ToolError("camera " + std::to_string(camera_id) +
                          ": refining fx and fy separately cannot be written as BAL",
                      "use --format txt or bin, or leave focal out of --refine");
    }
    if (options.RefinementOf(camera_id).principal_point) {
      throw ToolError("BAL has no principal point: --refine principal-point cannot be written as BAL",
                      "use --format txt or bin");
    }
  }
}

nlohmann::json ReportToJson(const BundleAdjustmentReport& report, const BundleAdjustmentOptions& options,
                            const std::string& in, const std::string& out, size_t filtered_observations,
                            size_t filtered_points) {
  nlohmann::json iterations = nlohmann::json::array();
  for (const BundleIteration& it : report.iterations) {
    iterations.push_back({{"iteration", it.iteration},
                          {"cost", it.cost},
                          {"cost_change", it.cost_change},
                          {"gradient_max_norm", it.gradient_max_norm},
                          {"step_norm", it.step_norm},
                          {"trust_region_radius", it.trust_region_radius},
                          {"step_accepted", it.step_accepted}});
  }
  // Times are left out of the JSON so that it is byte-identical across runs
  // and --threads; stderr prints them.
  return {{"written_by", WrittenBy("mvg-bundle")},
          {"input", in},
          {"output", out},
          {"loss", BundleLossName(options.loss)},
          {"loss_scale_px", options.loss_scale_px},
          {"linear_solver", report.linear_solver},
          {"minimizer", report.minimizer},
          {"images", report.num_images},
          {"points3D", report.num_points3D},
          {"observations", report.num_observations},
          {"observations_behind_camera_at_start", report.num_observations_behind_camera},
          {"parameters", report.num_parameters},
          {"initial_cost", report.initial_cost},
          {"final_cost", report.final_cost},
          {"initial_rms_px", report.initial_rms_px},
          {"final_rms_px", report.final_rms_px},
          {"iterations", report.num_iterations},
          {"termination", report.termination},
          {"converged", report.converged},
          {"message", report.message},
          {"filtered_observations", filtered_observations},
          {"filtered_points3D", filtered_points},
          {"per_iteration", iterations}};
}

// The library's defaults, the one place they live.
const BundleAdjustmentOptions kDefaults;

std::string WithDefault(const std::string& text, double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g", value);
  return text + " (default: " + buffer + ")";
}

struct Args {
  std::string in, out, format = "auto", report_path;
  std::string loss = BundleLossName(kDefaults.loss);
  double loss_scale_px = kDefaults.loss_scale_px;
  std::vector<std::string> refine = {"poses", "points", "focal", "extra"};
  std::string fix_images, fix_points, fix_cameras, local_images;
  double filter_px = 0;
  int max_iterations = kDefaults.max_num_iterations;
  double function_tolerance = kDefaults.function_tolerance;
  double gradient_tolerance = kDefaults.gradient_tolerance;
  double parameter_tolerance = kDefaults.parameter_tolerance;
  double initial_trust_region_radius = kDefaults.initial_trust_region_radius;
  std::string linear_solver = BundleLinearSolverName(kDefaults.linear_solver), preconditioner = "schur_jacobi";
  std::string minimizer = BundleMinimizerName(kDefaults.minimizer);
  int threads = 0;
  bool nondeterministic = false;
  bool drop_behind_camera = false;
  bool fix_aspect_ratio = false;
};

BundleAdjustmentOptions MakeOptions(const Args& args) {
  BundleAdjustmentOptions options;
  BundleLossFromName(args.loss, &options.loss);  // Checked by CLI11.
  options.loss_scale_px = args.loss_scale_px;
  if (!(args.loss_scale_px > 0) || !std::isfinite(args.loss_scale_px)) {
    throw UsageError("--loss-scale-px must be > 0: " + std::to_string(args.loss_scale_px));
  }
  auto has = [&](const char* what) { return std::find(args.refine.begin(), args.refine.end(), what) != args.refine.end(); };
  options.refine_poses = has("poses");
  options.refine_points = has("points");
  options.refine_cameras.focal_length = has("focal");
  options.refine_cameras.principal_point = has("principal-point");
  options.refine_cameras.extra_params = has("extra");
  options.refine_cameras.aspect_ratio = !args.fix_aspect_ratio;
  for (const camera_t camera_id : ParseIds<camera_t>(args.fix_cameras, "--fix-cameras")) {
    options.per_camera[camera_id] = CameraRefinement{false, false, false};
  }
  options.fixed_image_ids = ParseIds<image_t>(args.fix_images, "--fix-images");
  options.fixed_point3D_ids = ParseIds<point3D_t>(args.fix_points, "--fix-points");
  options.local_image_ids = ParseIds<image_t>(args.local_images, "--local-images");
  BundleLinearSolverFromName(args.linear_solver, &options.linear_solver);
  BundleMinimizerFromName(args.minimizer, &options.minimizer);  // Checked by CLI11.
  options.preconditioner =
      args.preconditioner == "cluster_jacobi" ? BundlePreconditioner::kClusterJacobi : BundlePreconditioner::kSchurJacobi;
  if (args.max_iterations < 0) throw UsageError("--max-iterations must be >= 0: " + std::to_string(args.max_iterations));
  options.max_num_iterations = args.max_iterations;
  for (const auto& [flag, value] : {std::pair<const char*, double>{"--function-tolerance", args.function_tolerance},
                                    {"--gradient-tolerance", args.gradient_tolerance},
                                    {"--parameter-tolerance", args.parameter_tolerance}}) {
    if (!(value >= 0)) throw UsageError(std::string(flag) + " must be >= 0: " + std::to_string(value));
  }
  options.function_tolerance = args.function_tolerance;
  options.gradient_tolerance = args.gradient_tolerance;
  options.parameter_tolerance = args.parameter_tolerance;
  if (!(args.initial_trust_region_radius > 0) || !std::isfinite(args.initial_trust_region_radius)) {
    throw UsageError("--initial-trust-region-radius must be > 0: " + std::to_string(args.initial_trust_region_radius));
  }
  options.initial_trust_region_radius = args.initial_trust_region_radius;
  if (args.threads < 0) throw UsageError("--threads must be >= 0: " + std::to_string(args.threads));
  options.num_threads = ResolveNumThreads(args.threads);
  options.deterministic = !args.nondeterministic;
  if (args.filter_px < 0 || !std::isfinite(args.filter_px)) {
    throw UsageError("--filter-px must be >= 0: " + std::to_string(args.filter_px));
  }
  return options;
}

void CheckIds(const Reconstruction& reconstruction, const BundleAdjustmentOptions& options, const std::string& in) {
  for (const image_t id : options.fixed_image_ids) {
    if (reconstruction.images.count(id) == 0) throw ToolError(in + ": --fix-images: no image " + std::to_string(id));
  }
  for (const image_t id : options.local_image_ids) {
    if (reconstruction.images.count(id) == 0) throw ToolError(in + ": --local-images: no image " + std::to_string(id));
  }
  for (const point3D_t id : options.fixed_point3D_ids) {
    if (reconstruction.points3D.count(id) == 0) throw ToolError(in + ": --fix-points: no point3D " + std::to_string(id));
  }
  for (const auto& [id, refinement] : options.per_camera) {
    if (reconstruction.cameras.count(id) == 0) throw ToolError(in + ": --fix-cameras: no camera " + std::to_string(id));
  }
}

int Run(const Args& args) {
  const BundleAdjustmentOptions options = MakeOptions(args);
  RequireDistinctFiles({{"IN", args.in}, {"--report", args.report_path}});
  RequireDistinctFiles({{"OUT", args.out}, {"--report", args.report_path}});
  Input input = Load(args.in);
  CheckIds(input.reconstruction, options, args.in);
  const std::string format = args.format == "auto" ? input.kind : args.format;
  if (format == "bal") {
    if (IsDir(args.out)) throw ToolError("output must be a file for BAL: " + args.out);
    CheckBalWritable(input.reconstruction, options);
  } else if (IsFile(args.out)) {
    throw ToolError("output must be a folder for a COLMAP model: " + args.out);
  }
  Log(1, "%s: %zu cameras, %zu images, %zu points3D, %zu observations\n", args.in.c_str(),
      input.reconstruction.cameras.size(), input.reconstruction.images.size(), input.reconstruction.points3D.size(),
      input.reconstruction.NumObservations());

  if (args.drop_behind_camera) {
    // An infinite threshold removes exactly what cannot be projected.
    size_t points_removed = 0;
    const size_t removed =
        FilterObservations(std::numeric_limits<double>::infinity(), &input.reconstruction, &points_removed);
    Log(1, "dropped %zu observations behind their camera and %zu points3D left with fewer than 2\n", removed,
        points_removed);
    CheckIds(input.reconstruction, options, args.in);
  }
  const BundleAdjustmentReport report = BundleAdjust(options, &input.reconstruction, [](const BundleIteration& it) {
    Log(1, "iter %3d  cost %.9e  change %+.3e  |grad| %.3e  |step| %.3e  radius %.3e  %s  %.3f s\n", it.iteration,
        it.cost, -it.cost_change, it.gradient_max_norm, it.step_norm, it.trust_region_radius,
        it.step_accepted ? "accepted" : "rejected", it.time_s);
  });
  if (!report.success) {
    throw ToolError(args.in + ": bundle adjustment failed: " + report.message, "nothing was written");
  }
  size_t filtered_observations = 0, filtered_points = 0;
  if (args.filter_px > 0) {
    filtered_observations = FilterObservations(args.filter_px, &input.reconstruction, &filtered_points);
  }

  std::string error;
  bool ok = false;
  if (format == "bal") {
    ok = WriteBal(input.reconstruction, args.out, &error);
  } else {
    EnsureDir(args.out);
    ok = WriteColmapModel(input.reconstruction, args.out, format == "txt" ? ModelFormat::kText : ModelFormat::kBinary,
                          &error, WrittenBy("mvg-bundle"));
  }
  if (!ok) throw ToolError(error);
  if (!args.report_path.empty()) {
    const nlohmann::json json =
        ReportToJson(report, options, args.in, args.out, filtered_observations, filtered_points);
    if (!WriteFileAtomic(args.report_path, json.dump(2) + "\n", &error)) throw ToolError(error);
  }

  Log(1, "%s: %zu images, %zu points3D, %zu observations (%zu behind their camera at the start), %s\n",
      args.in.c_str(), report.num_images, report.num_points3D, report.num_observations,
      report.num_observations_behind_camera, (report.linear_solver + ", " + report.minimizer).c_str());
  Log(1, "cost %.9g -> %.9g, RMS %.6f -> %.6f px, %d iterations, %.3f s: %s\n", report.initial_cost,
      report.final_cost, report.initial_rms_px, report.final_rms_px, report.num_iterations, report.time_s,
      report.termination.c_str());
  Log(2, "solver time: preprocessor %.3f s, residuals %.3f s, jacobians %.3f s, linear solver %.3f s\n",
      report.preprocessor_time_s, report.residual_time_s, report.jacobian_time_s, report.linear_solver_time_s);
  if (args.filter_px > 0) {
    Log(1, "filtered %zu observations above %g px, %zu points3D\n", filtered_observations, args.filter_px,
        filtered_points);
  }
  if (!report.converged && args.max_iterations > 0) {
    std::fprintf(stderr, "warning: not converged after %d iterations (%s); wrote the best model found to %s\n",
                 report.num_iterations, report.message.c_str(), args.out.c_str());
  }
  Log(1, "wrote %s (%s)\n", args.out.c_str(), format.c_str());
  return 0;
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-bundle");
  app.footer(kFooter);
  app.set_version_flag("--version", std::string("mvg-bundle ") + MVG_VERSION);
  bool quiet = false, verbose = false;
  Args args;
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors and warnings on stderr");
  app.add_flag("-v,--verbose", verbose, "Print more on stderr");
  app.add_option("IN", args.in, "COLMAP model folder (txt or bin) or BAL problem file")->required();
  app.add_option("OUT", args.out, "Output: a folder (COLMAP model; created if missing) or a BAL file")->required();
  app.add_option("--format", args.format, "Output format: auto (same as IN), txt, bin or bal (default: auto)")
      ->check(CLI::IsMember({"auto", "txt", "bin", "bal"}));
  app.add_option("--loss", args.loss, "Robust loss: trivial, huber, cauchy or soft_l1 (default: trivial)")
      ->check(CLI::IsMember({"trivial", "huber", "cauchy", "soft_l1"}));
  app.add_option("--loss-scale-px", args.loss_scale_px,
                 WithDefault("Reprojection error in pixels where the robust loss bends", kDefaults.loss_scale_px));
  app.add_option("--refine", args.refine,
                 "What moves, comma-separated: poses, points, focal, principal-point, extra (distortion) "
                 "(default: poses,points,focal,extra)")
      ->delimiter(',')
      ->check(CLI::IsMember({"poses", "points", "focal", "principal-point", "extra"}));
  app.add_option("--fix-images", args.fix_images, "Image ids whose poses stay fixed, e.g. 1,2 (default: none)");
  app.add_option("--fix-points", args.fix_points, "Point3D ids that stay fixed (default: none)");
  app.add_option("--fix-cameras", args.fix_cameras, "Camera ids whose parameters all stay fixed (default: none)");
  app.add_option("--local-images", args.local_images,
                 "Local adjustment: only these images and the points they see move; the other images seeing "
                 "those points stay fixed (default: none, adjust everything)");
  app.add_option("--filter-px", args.filter_px,
                 "After the solve, remove observations with a reprojection error above this (and points left "
                 "with fewer than 2); 0 keeps all (default: 0)");
  app.add_flag("--drop-behind-camera", args.drop_behind_camera,
               "Before the solve, remove observations of points behind their camera (and points left with "
               "fewer than 2), as COLMAP's bundle_adjuster does; by default they stay, with the mirrored "
               "projection BAL's solvers use");
  app.add_option("--max-iterations", args.max_iterations,
                 WithDefault("Levenberg-Marquardt iteration limit; 0 only evaluates", kDefaults.max_num_iterations));
  app.add_option("--function-tolerance", args.function_tolerance,
                 WithDefault("Stop when the cost's relative decrease (a compensated sum) over a "
                             "step, or the one predicted for the next step, falls below this; 1e-16 iterates "
                             "to the optimum in double precision, as colmap bundle_adjuster does",
                             kDefaults.function_tolerance));
  app.add_option("--gradient-tolerance", args.gradient_tolerance,
                 WithDefault("Stop when the max-norm of the projected gradient falls below this",
                             kDefaults.gradient_tolerance));
  app.add_option("--parameter-tolerance", args.parameter_tolerance,
                 WithDefault("Stop when |step| / |x| falls below this", kDefaults.parameter_tolerance));
  app.add_option("--initial-trust-region-radius", args.initial_trust_region_radius,
                 WithDefault("Levenberg-Marquardt's first trust-region radius (1 / damping); larger starts "
                             "closer to Gauss-Newton",
                             kDefaults.initial_trust_region_radius));
  app.add_option("--linear-solver", args.linear_solver,
                 "auto, dense_schur, sparse_schur or iterative_schur; auto picks dense up to 50 images, sparse "
                 "(SuiteSparse) up to 5000, iterative beyond (default: auto)")
      ->check(CLI::IsMember({"auto", "dense_schur", "sparse_schur", "iterative_schur"}));
  app.add_option("--preconditioner", args.preconditioner,
                 "For iterative_schur: schur_jacobi or cluster_jacobi (default: schur_jacobi)")
      ->check(CLI::IsMember({"schur_jacobi", "cluster_jacobi"}));
  app.add_flag("--fix-aspect-ratio", args.fix_aspect_ratio,
               "With focal in --refine: a camera's fy moves with its fx, keeping fy / fx as in the input "
               "(PINHOLE, OPENCV, OPENCV_FISHEYE, FULL_OPENCV; COLMAP refines them apart)");
  app.add_option("--minimizer", args.minimizer,
                 "ceres, or schur_lm: our Levenberg-Marquardt with the same steps and stopping rules, faster on "
                 "problems of up to 200 images (a dense reduced system; larger ones go to Ceres) and on every "
                 "thread with the same result (default: ceres)")
      ->check(CLI::IsMember({"ceres", "schur_lm"}));
  AddThreadsOption(app, &args.threads,
                   "schur_lm uses them all; Ceres runs on one thread unless --nondeterministic-threads (Ceres's parallel reductions sum "
                   "in scheduling order)")
      ->capture_default_str();
  app.add_flag("--nondeterministic-threads", args.nondeterministic,
               "Give Ceres --threads threads: faster on large problems, but the last digits of the result "
               "then vary from run to run");
  app.add_option("--report", args.report_path, "Write the report as JSON to this file (docs/formats.md)");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] { return Run(args); });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
