// bundle_gen: writes a generated bundle-adjustment problem (bench/bundle_problem.h)
// as a COLMAP model, perturbed as the acceptance tests perturb it, plus its
// ground truth; the input of scripts/bundle-scale.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "bench/bundle_problem.h"
#include "lib/io/colmap_model.h"
#include "lib/util/atomic_file.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app("Generate an aerial-survey bundle-adjustment problem (cameras on a grid looking down, about "
               "--observations-per-point views of each point) as a COLMAP model: OUT/input (perturbed poses, "
               "points and focal lengths, zero distortion) and OUT/truth.",
               "bundle_gen");
  app.footer("Example:\n  bundle_gen --images 1000 --points-per-image 300 --out /tmp/ba1000 --format bin");
  bench::BundleProblemOptions options;
  std::string out, format = "bin", camera_model = "PINHOLE";
  double rotation_deg = 1, center_fraction = 0.02, point_fraction = 0.01, focal_fraction = 0.01;
  bool quiet = false, verbose = false;
  app.add_option("--images", options.num_images, "Number of images (default: 100)")->check(CLI::Range(2, 1000000));
  app.add_option("--points-per-image", options.points_per_image, "Observations per image (default: 300)")
      ->check(CLI::Range(10, 100000));
  app.add_option("--observations-per-point", options.observations_per_point, "Mean track length (default: 6)")
      ->check(CLI::Range(2.0, 100.0));
  app.add_option("--camera-model", camera_model, "Camera model (default: PINHOLE)");
  app.add_flag("--camera-per-image", [&](int64_t) { options.shared_camera = false; },
               "One camera per image (default: one shared camera)");
  app.add_option("--noise-px", options.noise_px, "Observation noise sigma (default: 0.5)");
  app.add_option("--rotation-deg", rotation_deg, "Pose rotation perturbation (default: 1)");
  app.add_option("--center-fraction", center_fraction, "Camera centre perturbation / extent (default: 0.02)");
  app.add_option("--point-fraction", point_fraction, "Point perturbation / extent (default: 0.01)");
  double center_shift = 0, point_shift = 0;
  app.add_option("--center-shift", center_shift,
                 "Camera centre perturbation in scene units, overriding --center-fraction (default: 0 = unused)");
  app.add_option("--point-shift", point_shift,
                 "Point perturbation in scene units, overriding --point-fraction (default: 0 = unused)");
  app.add_option("--focal-fraction", focal_fraction, "Relative focal length error (default: 0.01)");
  app.add_option("--tilt-deg", options.tilt_deg, "Random camera rotation off nadir (default: 3)");
  app.add_option("--max-point-height", options.max_point_height, "Point heights in [0, this], cameras at 2 (default: 0.3)");
  app.add_option("--seed", options.seed, "Random seed (default: 1)");
  app.add_option("--out", out, "Output folder (input/ and truth/ inside)")->required();
  app.add_option("--format", format, "txt or bin (default: bin)")->check(CLI::IsMember({"txt", "bin"}));
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors");
  app.add_flag("-v,--verbose", verbose, "Print more");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] {
    const auto model_id = CameraModelIdFromName(camera_model);
    if (!model_id) throw ToolError("unknown --camera-model: " + camera_model, "one of " + AllCameraModelNames());
    options.camera_model = *model_id;
    bench::BundleProblem problem = bench::MakeBundleProblem(options);
    Reconstruction input = problem.truth;
    if (center_shift > 0) center_fraction = center_shift / problem.extent;
    if (point_shift > 0) point_fraction = point_shift / problem.extent;
    bench::PerturbBundleProblem(options.seed + 1, problem.extent, rotation_deg, center_fraction, point_fraction,
                                focal_fraction, &input);
    const ModelFormat model_format = format == "txt" ? ModelFormat::kText : ModelFormat::kBinary;
    std::string error;
    for (const auto& [name, model] : {std::pair<const char*, const Reconstruction*>{"truth", &problem.truth},
                                      {"input", &input}}) {
      const std::string dir = out + "/" + name;
      EnsureDir(dir);
      if (!WriteColmapModel(*model, dir, model_format, &error, WrittenBy("bundle_gen"))) throw ToolError(error);
    }
    Log(1, "wrote %s: %zu images, %zu points3D, %zu observations (%.2f per point, %.1f per image), extent %.3f\n",
        out.c_str(), input.images.size(), input.points3D.size(), input.NumObservations(),
        static_cast<double>(input.NumObservations()) / input.points3D.size(),
        static_cast<double>(input.NumObservations()) / input.images.size(), problem.extent);
    return 0;
  });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
