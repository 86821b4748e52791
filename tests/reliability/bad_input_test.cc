// The bad-input matrix of #16 over the tools (mvg-model, mvg-render,
// mvg-calibrate, mvg-essential, mvg-pnp, mvg-triangulate, mvg-bundle):
// missing, empty, truncated and random files, NaN/inf/negative/zero/huge flag
// values, unknown and duplicate ids, unwritable outputs, outputs colliding
// with inputs and with earlier runs. Every case must exit with its status (1
// bad input, 2 usage) and an "error:" line naming the file, line, option or
// value, and leave every existing output as it was (an earlier run's files
// sit in the output places, and are compared byte for byte afterwards).
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "tests/reliability/snapshot.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

namespace fs = std::filesystem;
using test::DataPath;
using test::ReadFile;
using test::Snapshot;
using test::RunCommand;
using test::ToolPath;
using test::WriteFile;


// Shared inputs, made once: a synthetic two-view scene (twoview-synth), a
// small rendered chessboard dataset, and earlier outputs in OUT/.
class BadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::MakeTempDir());
    const std::string& d = *dir_;
    ASSERT_EQ(RunCommand(std::string(MVG_BIN_DIR) + "/twoview-synth generate " + d + "/scene --images 4 --points 80")
                  .exit_code, 0);
    ASSERT_EQ(RunCommand(ToolPath("render") + " -q --scene builtin:chessboard --board chessboard:6x4:0.05 --views 4 "
                         "--image-size 320x240 --threads 2 --out " + d + "/board").exit_code, 0);
    // Earlier outputs every case must leave alone.
    ASSERT_EQ(RunCommand("mkdir -p " + d + "/out/model " + d + "/out/plots && cp " + d + "/scene/truth/* " + d +
                         "/out/model/ && echo earlier > " + d + "/out/report.json && echo earlier > " + d +
                         "/out/cameras.txt && echo earlier > " + d + "/out/plots/residuals.png && echo earlier > " +
                         d + "/out/g.txt && echo earlier > " + d + "/out/poses.txt && echo earlier > " + d +
                         "/out/problem.txt").exit_code, 0);
    // Bad files.
    WriteFile(d + "/empty", "");
    WriteFile(d + "/random", std::string("\x93\x01\xffGARBAGE\x00\x17 1 2 3\n\xfe", 18));
    const std::string matches = ReadFile(d + "/scene/matches.txt");
    WriteFile(d + "/truncated_matches.txt", matches.substr(0, matches.size() / 2));
    const std::string bal = ReadFile(DataPath("bal/dubrovnik-3-7-pre.txt"));
    WriteFile(d + "/truncated.bal", bal.substr(0, bal.size() / 3));
    const std::string corr = ReadFile(d + "/scene/correspondences.txt");
    // The first IMAGE block twice: a duplicate image id.
    const size_t first = corr.find("\nIMAGE ") + 1, second = corr.find("\nIMAGE ", first) + 1;
    WriteFile(d + "/duplicate_corr.txt", corr + corr.substr(first, second - first));
    WriteFile(d + "/outside.txt", "v1 0 0 0 5320 10\nv1 1 0 0 20 10\nv1 0 1 0 10 30\nv1 1 1 0 20 30\n");
    // A model whose camera is 2^32 + 1 pixels wide, and one of another scene.
    ASSERT_EQ(RunCommand("mkdir -p " + d + "/wide " + d + "/other && cp " + d + "/board/gt/* " + d + "/wide/ && cp " +
                         d + "/board/gt/* " + d + "/other/").exit_code, 0);
    std::string cameras = ReadFile(d + "/wide/cameras.txt");
    cameras = std::regex_replace(cameras, std::regex(" 320 240 "), " 4294967297 240 ");
    WriteFile(d + "/wide/cameras.txt", cameras);
    WriteFile(d + "/file", "a file, not a folder\n");
    // The scene's model without one image, for mvg-pnp --model.
    ASSERT_EQ(RunCommand(std::string(MVG_BIN_DIR) + "/twoview-synth drop " + d + "/scene/truth view_0.png " + d +
                         "/partial").exit_code, 0);
  }
  static void TearDownTestSuite() { delete dir_; }

  // Runs `tool args` (DIR in args replaced by the suite's folder) and checks
  // the exit status, that stderr has "error:" and every fragment, and that
  // OUT/ is unchanged and holds no temporary file.
  void Expect(const std::string& tool, std::string args, int exit_code, const std::vector<std::string>& fragments) {
    args = std::regex_replace(args, std::regex("DIR"), *dir_);
    const auto before = Snapshot(*dir_ + "/out");
    const auto r = RunCommand(ToolPath(tool) + " " + args);
    SCOPED_TRACE("mvg-" + tool + " " + args);
    EXPECT_EQ(r.exit_code, exit_code) << r.err;
    EXPECT_NE(r.err.find("error: "), std::string::npos) << r.err;
    for (std::string fragment : fragments) {
      fragment = std::regex_replace(fragment, std::regex("DIR"), *dir_);
      EXPECT_NE(r.err.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << r.err;
    }
    // A readable message: no 309-digit bounds, no bare exception names.
    EXPECT_EQ(r.err.find("17976931348623157"), std::string::npos) << r.err;
    for (const char* raw : {"error: stoi", "error: std::bad_alloc", "error: vector", "Check failed", "terminate called"}) {
      EXPECT_EQ(r.err.find(raw), std::string::npos) << r.err;
    }
    EXPECT_TRUE(Snapshot(*dir_ + "/out") == before) << "an existing output changed";
  }

  static std::string* dir_;
};
std::string* BadInput::dir_ = nullptr;

TEST_F(BadInput, Model) {
  Expect("model", "stats DIR/missing", 1, {"DIR/missing"});
  Expect("model", "stats DIR/empty", 1, {"DIR/empty"});
  Expect("model", "stats DIR/random", 1, {"DIR/random"});
  Expect("model", "convert DIR/truncated.bal DIR/out/model --format txt", 1, {"truncated.bal"});
  Expect("model", "convert DIR/scene/truth DIR/file/sub --format txt", 1, {"DIR/file/sub"});
  Expect("model", "convert DIR/scene/truth DIR/out/model --format nope", 2, {"--format"});
}

TEST_F(BadInput, RenderFlags) {
  const std::string base = "--scene builtin:chessboard --views 2 --image-size 64x48 --out DIR/out/render ";
  // Each flag with NaN and with a value out of its range (each run loads the
  // renderer's libraries, about a second on a busy machine: a few values only).
  for (const auto& [flag, bad] : std::vector<std::pair<std::string, std::string>>{
           {"--radius", "-5"}, {"--radius", "1e308"}, {"--noise-grey-levels", "-1"}, {"--blur-px", "inf"},
           {"--visibility-tolerance", "0"}, {"--max-half-fov-deg", "-inf"}, {"--elevation-deg", "90"},
           {"--min-overlap", "1.5"}, {"--min-depth", "-2"}}) {
    Expect("render", base + flag + " " + bad, 2, {flag, bad});
  }
  // NaN and infinity: refused by every float option of every tool
  // (RefuseNonFiniteNumbers in tools/cli.h).
  Expect("render", base + "--radius nan", 2, {"--radius", "nan"});
  Expect("render", base + "--visibility-tolerance -inf", 2, {"--visibility-tolerance", "-inf"});
  Expect("render", base + "--threads -1", 2, {"--threads", "-1", "at least 0"});
  Expect("render", base + "--views 0", 2, {"--views", "0"});
  Expect("render", base + "--supersample 0", 2, {"--supersample"});
  Expect("render", "--views 2 --image-size -640x480 --out DIR/out/render", 1, {"--image-size", "-640x480"});
  Expect("render", "--views 2 --image-size 4294967297x2 --out DIR/out/render", 1, {"--image-size"});
  Expect("render", "--scene builtin:chessboard --board chessboard:4294967297x2:0.04 --out DIR/out/render", 1,
         {"--board", "4294967297"});
  Expect("render", "--scene builtin:chessboard --board chessboard:3000x3000:0.04 --out DIR/out/render", 1,
         {"--board", "at most 200x200", "3000x3000"});
  Expect("render", "--scene builtin:chessboard --board chessboard:9x6:1e308 --out DIR/out/render", 1,
         {"--board", "1e308"});
  Expect("render", "--model DIR/wide --out DIR/out/render", 1, {"DIR/wide", "4294967297x240"});
  Expect("render", "--scene DIR/empty --out DIR/out/render", 1, {"DIR/empty"});
  Expect("render", "--scene DIR/random --out DIR/out/render", 1, {"DIR/random"});
  Expect("render", "--scene DIR/missing.glb --out DIR/out/render", 1, {"DIR/missing.glb"});
  Expect("render", "--views 2 --image-size 64x48 --out DIR/file", 1, {"DIR/file"});
}

TEST_F(BadInput, Calibrate) {
  const std::string images = "--images DIR/board/images --board chessboard:6x4:0.05 ";
  const std::string outs = "--out DIR/out/cameras.txt --report DIR/out/report.json --plots DIR/out/plots";
  Expect("calibrate", "--correspondences DIR/outside.txt --image-size 640x480 --camera-model PINHOLE " + outs, 1,
         {"outside.txt:1", "5320", "640x480"});
  Expect("calibrate", "--correspondences DIR/outside.txt --image-size -640x480 " + outs, 1,
         {"--image-size", "-640x480"});
  Expect("calibrate", "--correspondences DIR/empty --image-size 640x480 " + outs, 1, {"DIR/empty"});
  Expect("calibrate", "--correspondences DIR/random --image-size 640x480 " + outs, 1, {"DIR/random"});
  Expect("calibrate", "--correspondences DIR/missing --image-size 640x480 " + outs, 1, {"DIR/missing"});
  for (const char* threshold : {"0.001", "0.01"}) {
    Expect("calibrate", images + "--max-error-px " + threshold + " " + outs, 1,
           {"outlier rejection at " + std::string(threshold) + " px"});
  }
  for (const char* value : {"nan", "inf", "-1"}) Expect("calibrate", images + "--max-error-px " + std::string(value) + " " + outs, 2, {"--max-error-px", value});
  Expect("calibrate", images + "--camera-id 0 " + outs, 2, {"--camera-id", "at least 1", "'0'"});
  Expect("calibrate", images + "--threads -1 " + outs, 2, {"--threads", "-1"});
  Expect("calibrate", "--images DIR/board/images --board chessboard:4294967297x2:0.05 " + outs, 1,
         {"--board", "4294967297"});
  Expect("calibrate", "--images DIR/out/plots --board chessboard:6x4:0.05 " + outs, 1, {"DIR/out/plots"});
  // An unwritable --out: neither the report nor the plots may appear.
  Expect("calibrate", images + "--out DIR/file/cameras.txt --report DIR/out/new_report.json --plots DIR/out/plots",
         1, {"DIR/file/cameras.txt"});
}

TEST_F(BadInput, TwoViewTools) {
  const std::string cams = " --cameras DIR/scene/cameras.txt";
  for (const char* file : {"empty", "random", "missing", "truncated_matches.txt"}) {
    Expect("essential", std::string("--matches DIR/") + file + cams + " --out DIR/out/g.txt", 1, {file});
    Expect("triangulate", std::string("--model DIR/scene/poses_only --matches DIR/") + file + " --out DIR/out/model",
           1, {file});
  }
  for (const char* value : {"nan", "inf", "-1", "0"}) {
    Expect("essential", "--matches DIR/scene/matches.txt" + cams + " --out DIR/out/g.txt --max-error-px " + value, 2,
           {"--max-error-px", value});
  }
  Expect("essential", "--matches DIR/scene/matches.txt" + cams + " --out DIR/out/g.txt --threads -1", 2,
         {"--threads"});
  // Outputs colliding with an input or with each other (a copy of the
  // matches, so that a failure here cannot spoil the other cases).
  ASSERT_EQ(RunCommand("cp " + *dir_ + "/scene/matches.txt " + *dir_ + "/collide.txt").exit_code, 0);
  Expect("essential", "--matches DIR/collide.txt" + cams + " --out DIR/collide.txt", 2,
         {"--out and --matches are the same file", "DIR/collide.txt"});
  Expect("essential", "--matches DIR/collide.txt --cameras DIR/scene/../scene/cameras.txt --out DIR/scene/cameras.txt",
         2, {"same file"});
  Expect("pnp", "--correspondences DIR/scene/correspondences.txt" + cams + " --out DIR/scene/correspondences.txt", 2,
         {"same file"});
  Expect("pnp", "--correspondences DIR/duplicate_corr.txt" + cams + " --out DIR/out/poses.txt", 1,
         {"duplicate_corr.txt:", "second IMAGE line"});
  Expect("pnp", "--correspondences DIR/empty" + cams + " --out DIR/out/poses.txt", 1, {"DIR/empty"});
  // An unwritable --out-poses: the model (--out) must not be written either.
  Expect("pnp", "--model DIR/partial --matches DIR/scene/matches.txt --out DIR/out/model "
                "--out-poses DIR/file/poses.txt", 1, {"DIR/file/poses.txt"});
  Expect("pnp", "--model DIR/other --matches DIR/scene/matches.txt --out DIR/out/model", 1,
         {"share no image name", "DIR/other"});
  Expect("triangulate", "--model DIR/other --matches DIR/scene/matches.txt --out DIR/out/model", 1,
         {"no image of the matches file is in the model"});
  Expect("triangulate", "--model DIR/scene/poses_only --matches DIR/scene/matches.txt --out DIR/file", 1,
         {"DIR/file"});
}

TEST_F(BadInput, Bundle) {
  Expect("bundle", "DIR/truncated.bal DIR/out/problem.txt", 1, {"truncated.bal"});
  Expect("bundle", "DIR/empty DIR/out/problem.txt", 1, {"DIR/empty"});
  Expect("bundle", "DIR/random DIR/out/problem.txt", 1, {"DIR/random"});
  const std::string bal = DataPath("bal/dubrovnik-3-7-pre.txt");
  for (const char* value : {"nan", "inf", "-1"}) {
    Expect("bundle", bal + " DIR/out/problem.txt --max-iterations " + value, 2, {"--max-iterations"});
    Expect("bundle", bal + " DIR/out/problem.txt --loss-scale-px " + std::string(value), 2, {"--loss-scale-px"});
  }
  Expect("bundle", bal + " DIR/out/problem.txt --threads -1", 2, {"--threads"});
  Expect("bundle", bal + " DIR/out/problem.txt --report DIR/out/problem.txt", 2, {"same file"});
}

}  // namespace
}  // namespace mvg
