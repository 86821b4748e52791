// twoview-synth: the test helper behind scripts/demo-twoview.sh.
//   twoview-synth generate DIR [--seed N] [--noise-px S] [--outlier-ratio R] [--images N] [--points N]
//   twoview-synth from-render GT_MODEL DIR [--seed N] [--noise-px S] [--outlier-ratio R]
//   twoview-synth evaluate DIR [--geometries FILE] [--poses FILE] [--points MODEL] [--registered MODEL]
//   twoview-synth drop MODEL NAME OUT
// generate writes the scene of synthetic_scene.h; from-render the same from
// the ground truth of mvg-render (its gt/ model); evaluate prints the errors
// of tool outputs against DIR/truth; drop writes MODEL without image NAME.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "lib/io/colmap_model.h"
#include "lib/util/atomic_file.h"
#include "lib/util/text.h"
#include "tests/twoview/synthetic_scene.h"

namespace mvg::synthetic {
namespace {

int Fail(const std::string& what) {
  std::fprintf(stderr, "error: %s\n", what.c_str());
  return 1;
}

void Print(const char* what, const ErrorStats& s, const char* unit, double scale = 1) {
  std::printf("%s: %zu, median %.5f%s, p95 %.5f%s, max %.5f%s\n", what, s.count, s.median * scale, unit,
              s.p95 * scale, unit, s.max * scale, unit);
}

int Main(int argc, char** argv) {
  if (argc < 3) return Fail("usage: twoview-synth generate|evaluate|drop ...");
  const std::string command = argv[1];
  std::map<std::string, std::string> flags;
  std::vector<std::string> args;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && i + 1 < argc) {
      flags[a] = argv[++i];
    } else {
      args.push_back(a);
    }
  }
  std::string error;
  if (command == "generate" || command == "from-render") {
    SceneOptions options;
    if (flags.count("--seed")) options.seed = std::stoull(flags["--seed"]);
    if (flags.count("--noise-px")) options.noise_px = std::stod(flags["--noise-px"]);
    if (flags.count("--outlier-ratio")) options.outlier_ratio = std::stod(flags["--outlier-ratio"]);
    if (flags.count("--images")) options.num_images = std::stoi(flags["--images"]);
    if (flags.count("--points")) options.num_points = std::stoi(flags["--points"]);
    Scene scene;
    if (command == "generate") {
      if (args.size() != 1) return Fail("usage: twoview-synth generate DIR [options]");
      scene = MakeScene(options);
    } else {
      if (args.size() != 2) return Fail("usage: twoview-synth from-render GT_MODEL DIR [options]");
      Reconstruction rendered;
      if (!ReadColmapModel(args[0], &rendered, &error)) return Fail(error);
      scene = SceneFromTruth(rendered, options);
    }
    if (!WriteScene(scene, args.back(), &error)) return Fail(error);
    size_t matches = 0;
    for (const auto& pair : scene.features.pairs) matches += pair.matches.size();
    std::printf("scene: %zu images, %zu points3D, %zu pairs, %zu matches (%.0f%% outliers), noise %.2f px, extent %.3f\n",
                scene.truth.images.size(), scene.truth.points3D.size(), scene.features.pairs.size(), matches,
                100 * options.outlier_ratio, options.noise_px, scene.extent);
    return 0;
  }
  if (command == "drop") {
    Reconstruction model;
    if (args.size() != 3) return Fail("usage: twoview-synth drop MODEL NAME OUT");
    if (!ReadColmapModel(args[0], &model, &error)) return Fail(error);
    RemoveImage(&model, args[1]);
    if (system(("mkdir -p '" + args[2] + "'").c_str()) != 0) return Fail("cannot create " + args[2]);
    if (!WriteColmapModel(model, args[2], ModelFormat::kText, &error)) return Fail(error);
    return 0;
  }
  if (command != "evaluate") return Fail("unknown command: " + command);
  const std::string dir = args.at(0);
  Reconstruction truth;
  if (!ReadColmapModel(dir + "/truth", &truth, &error)) return Fail(error);
  std::string extent_text;
  if (!ReadFileToString(dir + "/extent.txt", &extent_text, &error)) return Fail(error);
  const double extent = std::stod(extent_text);
  if (flags.count("--geometries")) {
    std::vector<TwoViewGeometry> geometries;
    if (!ReadTwoViewGeometries(flags["--geometries"], &geometries, &error)) return Fail(error);
    size_t without_pose = 0;
    std::map<std::string, int> configs;
    for (const TwoViewGeometry& g : geometries) configs[TwoViewConfigName(g.config)]++;
    Print("mvg-essential relative rotation error", EvaluateGeometries(truth, geometries, &without_pose), " deg");
    std::printf("mvg-essential pairs:");
    for (const auto& [name, count] : configs) std::printf(" %s=%d", name.c_str(), count);
    std::printf("; without a pose: %zu of %zu\n", without_pose, geometries.size());
  }
  if (flags.count("--poses")) {
    std::vector<ImagePose> poses;
    if (!ReadPoses(flags["--poses"], &poses, &error)) return Fail(error);
    size_t failed = 0;
    Print("mvg-pnp rotation error", EvaluatePoses(truth, poses, &failed), " deg");
    std::printf("mvg-pnp images without solution: %zu of %zu\n", failed, poses.size());
  }
  if (flags.count("--points")) {
    Reconstruction model;
    if (!ReadColmapModel(flags["--points"], &model, &error)) return Fail(error);
    size_t wrong = 0;
    Print("mvg-triangulate point error / scene extent", EvaluatePoints(truth, extent, model, &wrong), "%", 100);
    std::printf("mvg-triangulate points: %zu (truth %zu), tracks mixing true points: %zu\n", model.points3D.size(),
                truth.points3D.size(), wrong);
  }
  if (flags.count("--registered")) {
    Reconstruction model;
    if (!ReadColmapModel(flags["--registered"], &model, &error)) return Fail(error);
    Print("registered model rotation error", EvaluateModelPoses(truth, model), " deg");
  }
  return 0;
}

}  // namespace
}  // namespace mvg::synthetic

int main(int argc, char** argv) { return mvg::synthetic::Main(argc, argv); }
