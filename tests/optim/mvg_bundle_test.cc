// End-to-end tests of mvg-bundle: the binary is run as a user would.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bench/bundle_problem.h"
#include "lib/io/bal.h"
#include "lib/io/colmap_model.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

using test::RunCommand;

const std::string kLadybug = test::DataPath("bal/ladybug-49-1800-pre.txt");

std::string Bundle() { return test::ToolPath("bundle"); }

bool Exists(const std::string& path) { return RunCommand("test -e " + path).exit_code == 0; }

nlohmann::json ReadJson(const std::string& path) { return nlohmann::json::parse(test::ReadFile(path)); }

// A small perturbed survey written as a COLMAP model in `format`.
std::string WriteProblem(const std::string& dir, ModelFormat format) {
  bench::BundleProblemOptions options;
  options.num_images = 9;
  options.camera_model = CameraModelId::kOpenCV;
  bench::BundleProblem problem = bench::MakeBundleProblem(options);
  bench::PerturbBundleProblem(3, problem.extent, 1.0, 0.02, 0.01, 0.01, &problem.truth);
  const std::string model = dir + "/model";
  RunCommand("mkdir -p " + model);
  std::string error;
  EXPECT_TRUE(WriteColmapModel(problem.truth, model, format, &error)) << error;
  return model;
}

TEST(MvgBundle, HelpHasDescriptionOptionsAndExample) {
  const auto result = RunCommand(Bundle() + " --help");
  EXPECT_EQ(result.exit_code, 0);
  for (const char* text : {"Examples:", "--loss", "--loss-scale-px", "--report", "--threads", "--refine",
                           "--fix-images", "--filter-px", "--max-iterations", "--linear-solver", "--quiet",
                           "default: trivial"}) {
    EXPECT_NE(result.out.find(text), std::string::npos) << text;
  }
  EXPECT_EQ(RunCommand(Bundle() + " --loss nonsense a b").exit_code, 2);
  EXPECT_EQ(RunCommand(Bundle()).exit_code, 2);
}

// The acceptance run on real data, BAL in and out, and the output's round trip.
TEST(MvgBundle, LadybugBalToBal) {
  const std::string dir = test::MakeTempDir();
  const auto result = RunCommand(Bundle() + " " + kLadybug + " " + dir + "/out.txt --report " + dir + "/report.json");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.err.find("iter   1"), std::string::npos) << result.err;  // A line per iteration.
  const nlohmann::json report = ReadJson(dir + "/report.json");
  EXPECT_LE(report["final_cost"].get<double>(), 3004.4);
  EXPECT_EQ(report["observations"].get<int>(), 10863);
  EXPECT_EQ(report["observations_behind_camera_at_start"].get<int>(), 31);
  EXPECT_EQ(report["termination"], "convergence");
  EXPECT_EQ(report["per_iteration"].size(), report["iterations"].get<size_t>() + 1);
  // The output is BAL: readable, same counts, and its cost is the reported one.
  Reconstruction out;
  std::string error;
  ASSERT_TRUE(ReadBal(dir + "/out.txt", &out, &error)) << error;
  EXPECT_EQ(out.NumObservations(), 10863u);
  EXPECT_EQ(out.images.size(), 49u);
  const auto again = RunCommand(Bundle() + " -q " + dir + "/out.txt " + dir + "/again.txt --max-iterations 0 --report " +
                                dir + "/again.json");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NEAR(ReadJson(dir + "/again.json")["initial_cost"].get<double>(), report["final_cost"].get<double>(),
              1e-6 * report["final_cost"].get<double>());
}

TEST(MvgBundle, ByteIdenticalForAnyThreadCount) {
  const std::string dir = test::MakeTempDir();
  const std::string model = WriteProblem(dir, ModelFormat::kBinary);
  for (const char* threads : {"1", "2"}) {
    const auto result = RunCommand("cd " + dir + " && " + Bundle() + " -q model out" + threads + " --threads " +
                                   threads + " --report report" + threads + ".json");
    ASSERT_EQ(result.exit_code, 0) << result.err;
  }
  for (const char* file : {"cameras.bin", "images.bin", "points3D.bin"}) {
    EXPECT_EQ(test::ReadFile(dir + "/out1/" + file), test::ReadFile(dir + "/out2/" + file)) << file;
  }
  nlohmann::json r1 = ReadJson(dir + "/report1.json"), r2 = ReadJson(dir + "/report2.json");
  for (nlohmann::json* r : {&r1, &r2}) {
    r->erase("written_by");
    r->erase("output");
  }
  EXPECT_EQ(r1.dump(), r2.dump());
  // Binary in, binary out; txt on request, with the tool named on top.
  ASSERT_EQ(RunCommand(Bundle() + " -q " + model + " " + dir + "/txt --format txt").exit_code, 0);
  EXPECT_EQ(test::ReadFile(dir + "/txt/cameras.txt").rfind("# mvg-bundle", 0), 0u);
}

// --minimizer schur_lm on real data: Ceres's optimum (the same iterations, the
// cost to 1e-12), and the same bytes on 1 and 2 threads.
TEST(MvgBundle, SchurLmMinimizerMatchesCeresOnLadybug) {
  const std::string dir = test::MakeTempDir();
  for (const std::string run : {"ceres 1", "schur_lm 1", "schur_lm 2"}) {
    const std::string minimizer = run.substr(0, run.find(' ')), threads = run.substr(run.find(' ') + 1);
    const std::string name = minimizer + threads;
    const auto result = RunCommand(Bundle() + " -q " + kLadybug + " " + dir + "/" + name + ".txt --minimizer " +
                                   minimizer + " --threads " + threads + " --report " + dir + "/" + name + ".json");
    ASSERT_EQ(result.exit_code, 0) << result.err;
  }
  const nlohmann::json ceres = ReadJson(dir + "/ceres1.json"), ours = ReadJson(dir + "/schur_lm1.json");
  EXPECT_EQ(ceres["minimizer"], "ceres");
  EXPECT_EQ(ours["minimizer"], "schur_lm");
  EXPECT_EQ(ours["termination"], "convergence");
  EXPECT_EQ(ours["iterations"], ceres["iterations"]);
  EXPECT_NEAR(ours["final_cost"].get<double>(), ceres["final_cost"].get<double>(),
              1e-12 * ceres["final_cost"].get<double>());
  EXPECT_EQ(test::ReadFile(dir + "/schur_lm1.txt"), test::ReadFile(dir + "/schur_lm2.txt"));
  EXPECT_EQ(RunCommand(Bundle() + " --minimizer nonsense " + kLadybug + " " + dir + "/x.txt").exit_code, 2);
}

TEST(MvgBundle, IterationLimitWritesTheBestModelAndSaysSo) {
  const std::string dir = test::MakeTempDir();
  const std::string model = WriteProblem(dir, ModelFormat::kText);
  const auto result = RunCommand(Bundle() + " " + model + " " + dir + "/out --max-iterations 1 --report " + dir +
                                 "/r.json");
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.err.find("warning: not converged"), std::string::npos) << result.err;
  EXPECT_TRUE(Exists(dir + "/out/points3D.txt"));
  const nlohmann::json report = ReadJson(dir + "/r.json");
  EXPECT_FALSE(report["converged"].get<bool>());
  EXPECT_LT(report["final_cost"].get<double>(), report["initial_cost"].get<double>());
}

TEST(MvgBundle, FilterRemovesLargeErrors) {
  const std::string dir = test::MakeTempDir();
  const std::string model = WriteProblem(dir, ModelFormat::kText);
  const auto result = RunCommand(Bundle() + " -q " + model + " " + dir + "/out --filter-px 0.5 --report " + dir +
                                 "/r.json");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const nlohmann::json report = ReadJson(dir + "/r.json");
  const size_t filtered = report["filtered_observations"].get<size_t>();
  EXPECT_GT(filtered, 0u);
  Reconstruction out;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(dir + "/out", &out, &error)) << error;
  EXPECT_EQ(out.NumObservations(), report["observations"].get<size_t>() - filtered);
  for (const auto& [id, point3D] : out.points3D) {
    for (const TrackElement& element : point3D.track) EXPECT_LE(out.ReprojectionErrorPx(point3D, element), 0.5);
  }
}

// Each bad input: "error: ..." naming the problem, exit 1, nothing written.
TEST(MvgBundle, BadInputIsAClearErrorAndWritesNothing) {
  const std::string dir = test::MakeTempDir();
  const std::string model = WriteProblem(dir, ModelFormat::kText);
  const std::string cameras = test::ReadFile(model + "/cameras.txt");
  const std::string images = test::ReadFile(model + "/images.txt");
  const std::string points = test::ReadFile(model + "/points3D.txt");
  auto make = [&](const std::string& name, const std::string& c, const std::string& i, const std::string& p) {
    const std::string path = dir + "/" + name;
    RunCommand("mkdir -p " + path);
    test::WriteFile(path + "/cameras.txt", c);
    test::WriteFile(path + "/images.txt", i);
    test::WriteFile(path + "/points3D.txt", p);
    return path;
  };
  // An image whose camera is missing: the camera line removed.
  const std::string missing_camera = make("missing_camera", "# no cameras\n", images, points);
  // NaN in a camera parameter (OPENCV: fx is the 5th field).
  std::string nan_cameras = cameras;
  {
    const size_t line = nan_cameras.find("\n1 OPENCV") + 1;
    const size_t fx = nan_cameras.find(' ', nan_cameras.find(' ', nan_cameras.find(' ', nan_cameras.find(' ', line) + 1) + 1) + 1) + 1;
    const size_t end = nan_cameras.find(' ', fx);
    nan_cameras.replace(fx, end - fx, "nan");
  }
  const std::string nan_model = make("nan", nan_cameras, images, points);
  // A point seen once (consistent otherwise).
  Reconstruction once;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(model, &once, &error)) << error;
  {
    Point3D& point3D = once.points3D.begin()->second;
    while (point3D.track.size() > 1) {
      const TrackElement element = point3D.track.back();
      once.images.at(element.image_id).points2D[element.point2D_idx].point3D_id = kInvalidPoint3DId;
      point3D.track.pop_back();
    }
  }
  const std::string seen_once = dir + "/seen_once";
  RunCommand("mkdir -p " + seen_once);
  ASSERT_TRUE(WriteColmapModel(once, seen_once, ModelFormat::kText, &error)) << error;
  // A truncated BAL file.
  const std::string ladybug = test::ReadFile(kLadybug);
  test::WriteFile(dir + "/truncated.txt", ladybug.substr(0, ladybug.size() / 2));

  const std::vector<std::pair<std::string, std::string>> cases = {
      {missing_camera, "camera"}, {nan_model, "nan"}, {seen_once, "seen by 1 image"}, {dir + "/truncated.txt", "truncated"}};
  int n = 0;
  for (const auto& [input, expected] : cases) {
    SCOPED_TRACE(input);
    const std::string out = dir + "/out" + std::to_string(n++);
    const auto result = RunCommand(Bundle() + " " + input + " " + out + " --report " + out + ".json");
    EXPECT_EQ(result.exit_code, 1) << result.err;
    EXPECT_EQ(result.err.rfind("error: ", 0), 0u) << result.err;
    std::string lower = result.err;
    std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
    EXPECT_NE(lower.find(expected), std::string::npos) << result.err;
    EXPECT_FALSE(Exists(out)) << out;
    EXPECT_FALSE(Exists(out + ".json"));
  }
  // An OPENCV model cannot be written as BAL: refused before any work.
  const auto bal = RunCommand(Bundle() + " " + model + " " + dir + "/out.bal --format bal");
  EXPECT_EQ(bal.exit_code, 1);
  EXPECT_NE(bal.err.find("cannot be written as BAL"), std::string::npos) << bal.err;
  EXPECT_FALSE(Exists(dir + "/out.bal"));
  // Unknown ids in options.
  const auto ids = RunCommand(Bundle() + " " + model + " " + dir + "/o --fix-images 999");
  EXPECT_EQ(ids.exit_code, 1);
  EXPECT_NE(ids.err.find("no image 999"), std::string::npos) << ids.err;
  // Bad solver options are usage errors (exit 2), checked before any work.
  for (const std::string option : {"--initial-trust-region-radius 0", "--function-tolerance -1"}) {
    const auto bad = RunCommand(Bundle() + " " + model + " " + dir + "/bad " + option);
    EXPECT_EQ(bad.exit_code, 2) << option << ": " << bad.err;
    EXPECT_NE(bad.err.find(option.substr(0, option.find(' '))), std::string::npos) << bad.err;
    EXPECT_FALSE(Exists(dir + "/bad"));
  }
}

}  // namespace
}  // namespace mvg
