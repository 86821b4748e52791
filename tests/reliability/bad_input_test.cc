// The bad-input matrix of #16 over the tools (mvg-model, mvg-render,
// mvg-calibrate, mvg-essential, mvg-pnp, mvg-triangulate, mvg-bundle,
// mvg-match, mvg-sfm, mvg-eval):
// missing, empty, truncated and random files, NaN/inf/negative/zero/huge flag
// values, unknown and duplicate ids, unwritable outputs, outputs colliding
// with inputs and with earlier runs. Every case must exit with its status (1
// bad input, 2 usage) and an "error:" line naming the file, line, option or
// value, and leave every existing output as it was (an earlier run's files
// sit in the output places, and are compared byte for byte afterwards).
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include <unistd.h>

#include "tests/reliability/bad_files.h"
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
    // An image claiming 30000x30000 pixels (a PNG of zeros that size is
    // under 1 MB; decoding it took mvg-match 3.3 GB and over a minute).
    ASSERT_EQ(RunCommand("mkdir -p " + d + "/bomb").exit_code, 0);
    WriteFile(d + "/bomb/huge.png", test::PngHeaderOnly(30000, 30000));
    // Keypoints and matches of the rendered board (mvg-match, mvg-eval).
    ASSERT_EQ(RunCommand(ToolPath("match") + " -q --threads 2 --images " + d + "/board/images --out " + d +
                         "/board/matches.bin").exit_code, 0);
    ASSERT_EQ(RunCommand("mkdir -p " + d + "/out/sfm/0 && echo earlier > " + d + "/out/sfm/0/cameras.txt").exit_code, 0);
  }
  static void TearDownTestSuite() { delete dir_; }

  // Runs `tool args` (DIR in args replaced by the suite's folder) and checks
  // the exit status, that stderr has "error:" and every fragment, and that
  // OUT/ is unchanged and holds no temporary file.
  // `runner` prefixes the command (ReadOnlyOutputFolder runs the tools as
  // an unprivileged user), and `watched` is the folder that must not change.
  void Expect(const std::string& tool, std::string args, int exit_code, const std::vector<std::string>& fragments,
              const std::string& runner = "", const std::string& watched = "out") {
    args = std::regex_replace(args, std::regex("DIR"), *dir_);
    const auto before = Snapshot(*dir_ + "/" + watched);
    const auto r = RunCommand(runner + ToolPath(tool) + " " + args);
    SCOPED_TRACE("mvg-" + tool + " " + args);
    EXPECT_EQ(r.exit_code, exit_code) << r.err;
    EXPECT_NE(r.err.find("error: "), std::string::npos) << r.err;
    for (std::string fragment : fragments) {
      fragment = std::regex_replace(fragment, std::regex("DIR"), *dir_);
      EXPECT_NE(r.err.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << r.err;
    }
    // A readable message: no 309-digit bounds or values, no bare exception names.
    EXPECT_EQ(r.err.find("17976931348623157"), std::string::npos) << r.err;
    EXPECT_FALSE(std::regex_search(r.err, std::regex("[0-9]{25}"))) << r.err;
    for (const char* raw : {"error: stoi", "error: std::bad_alloc", "error: vector", "Check failed", "terminate called"}) {
      EXPECT_EQ(r.err.find(raw), std::string::npos) << r.err;
    }
    EXPECT_TRUE(Snapshot(*dir_ + "/" + watched) == before) << "an existing output changed";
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
  Expect("calibrate", "--images DIR/bomb --board chessboard:6x4:0.05 " + outs, 1,
         {"DIR/bomb/huge.png", "30000x30000 pixels"});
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
  // A valid matches file of one image has no pair to verify: an error, not
  // an empty geometries file with exit 0.
  WriteFile(*dir_ + "/one_image.txt", "IMAGE 1 1 a.png 1 0 0\n10 20\n");
  Expect("essential", "--matches DIR/one_image.txt" + cams + " --out DIR/out/g.txt", 1,
         {"DIR/one_image.txt", "no image pairs to verify (1 image)"});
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

TEST_F(BadInput, Match) {
  const std::string features = "--features DIR/board/matches.bin ";
  Expect("match", "--images DIR/missing --out DIR/out/g.txt", 1, {"DIR/missing"});
  // Every "image" unreadable (the earlier plots are text): named, and no output.
  Expect("match", "--images DIR/out/plots --out DIR/out/g.txt", 1, {"DIR/out/plots"});
  // Refused before decoding, by the size its header claims.
  Expect("match", "--images DIR/bomb --out DIR/out/g.txt", 1, {"DIR/bomb/huge.png", "30000x30000 pixels"});
  for (const char* file : {"empty", "random", "truncated_matches.txt", "missing"}) {
    Expect("match", std::string("--features DIR/") + file + " --out DIR/out/g.txt", 1, {file});
  }
  // Outputs over an input or over each other.
  Expect("match", features + "--out DIR/board/matches.bin", 2, {"same file", "DIR/board/matches.bin"});
  Expect("match", features + "--out DIR/out/g.txt --verify --geometries DIR/out/g.txt", 2, {"same file"});
  Expect("match", features + "--out DIR/out/g.txt --mode pairs --pairs DIR/out/g.txt", 2, {"same file"});
  // An unwritable output stops the run before any work.
  Expect("match", "--images DIR/board/images --out DIR/file/m.bin", 1, {"--out", "DIR/file/m.bin"});
  for (const auto& [flag, bad] : std::vector<std::pair<std::string, std::string>>{
           {"--max-ratio", "nan"}, {"--max-ratio", "0"}, {"--max-distance", "inf"}, {"--max-features", "-1"},
           {"--max-features", "99999999999999"}, {"--max-error-px", "0"}, {"--confidence", "1"},
           {"--min-inliers", "7"}, {"--threads", "-1"}, {"--octave-resolution", "21"}, {"--edge-threshold", "1"},
           {"--max-cycle-error-deg", "-inf"}, {"--min-inlier-ratio", "1.5"}}) {
    const bool verify = flag == "--max-error-px" || flag == "--confidence" || flag == "--min-inliers";
    Expect("match", features + "--out DIR/out/g.txt " + flag + " " + bad +
                        (verify ? " --verify --geometries DIR/out/poses.txt" : ""), 2, {flag});
  }
  // Contradictory flags: usage errors.
  Expect("match", features + "--out DIR/out/g.txt --verify", 2, {"--verify"});
  Expect("match", features + "--images DIR/board/images --out DIR/out/g.txt", 2, {"--images", "--features"});
  Expect("match", features + "--out DIR/out/g.txt --mode pairs", 2, {"--pairs"});
  Expect("match", features + "--out DIR/out/g.txt --mode sequential --overlap 0", 2, {"--overlap"});
  Expect("match", features + "--out DIR/out/g.txt --mode pairs --pairs DIR/empty", 1, {"DIR/empty", "empty file"});
  Expect("match", features + "--out DIR/out/g.txt --mode pairs --pairs DIR/random", 1, {"DIR/random:1"});
  Expect("match", "--from-colmap-db DIR/random --out DIR/out/g.txt", 1, {"DIR/random"});
  Expect("match", "--from-colmap-db DIR/empty --out DIR/out/g.txt", 1, {"DIR/empty"});
}

TEST_F(BadInput, Sfm) {
  const std::string scene = "--matches DIR/scene/matches.txt --cameras DIR/scene/cameras.txt ";
  const std::string out = "--out DIR/out/sfm ";
  for (const char* file : {"empty", "random", "truncated_matches.txt", "missing"}) {
    Expect("sfm", std::string("--matches DIR/") + file + " --cameras DIR/scene/cameras.txt " + out, 1, {file});
    Expect("sfm", scene + "--geometries DIR/" + file + " " + out, 1, {file});
  }
  Expect("sfm", "--matches DIR/scene/matches.txt --cameras DIR/random " + out, 1, {"DIR/random"});
  Expect("sfm", "--colmap-db DIR/random " + out, 1, {"DIR/random"});
  // The log over an input, the models over a file.
  Expect("sfm", scene + out + "--log DIR/scene/matches.txt", 2, {"same file", "DIR/scene/matches.txt"});
  Expect("sfm", scene + "--out DIR/file", 1, {"DIR/file"});
  Expect("sfm", scene + "--out DIR/file/sparse", 1, {"DIR/file/sparse"});
  // --image-size is checked even when --cameras makes it unused.
  Expect("sfm", scene + out + "--image-size -640x480", 1, {"--image-size", "-640x480"});
  Expect("sfm", "--matches DIR/scene/matches.txt " + out + "--image-size 4294967297x2", 1, {"--image-size"});
  for (const auto& [flag, bad] : std::vector<std::pair<std::string, std::string>>{
           {"--max-error-px", "nan"}, {"--max-error-px", "-1"}, {"--pnp-max-error-px", "0"},
           {"--init-min-tri-angle-deg", "1e308"}, {"--min-tri-angle-deg", "-5"}, {"--global-ba-ratio", "0.5"},
           {"--min-model-size", "1"}, {"--init-min-inliers", "2"}, {"--threads", "-1"}, {"--local-ba-images", "-1"}}) {
    Expect("sfm", scene + out + flag + " " + bad, 2, {flag});
  }
  Expect("sfm", "--matches DIR/scene/matches.txt " + out + "--camera-model NOPE --image-size 640x480", 1,
         {"--camera-model", "NOPE"});
  Expect("sfm", "--colmap-db DIR/random " + scene + out, 2, {"--colmap-db", "--matches"});
  Expect("sfm", "--images DIR/bomb " + out, 1, {"DIR/bomb/huge.png", "30000x30000 pixels"});
  Expect("sfm", out, 2, {"nothing to map"});
}

// Outputs over an earlier run's: a run with fewer models or the other
// format leaves nothing a reader would take for its result.
TEST_F(BadInput, SfmLeavesNoStaleModel) {
  const std::string d = *dir_ + "/stale";
  ASSERT_EQ(RunCommand("mkdir -p " + d + "/5 && cp -r " + *dir_ + "/scene/truth " + d + "/0 && cp -r " + *dir_ +
                       "/scene/truth " + d + "/1 && cp -r " + *dir_ + "/scene/truth " + d + "/2").exit_code, 0);
  const auto r = RunCommand(ToolPath("sfm") + " -q --matches " + *dir_ + "/scene/matches.txt --cameras " + *dir_ +
                            "/scene/cameras.txt --format bin --out " + d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d + "/0/images.bin"));
  EXPECT_FALSE(fs::exists(d + "/0/images.txt")) << "the earlier text model survived beside the new binary one";
  for (int k = 1; k <= 2; ++k) {
    // A second model only if this run made one, and then in its format.
    EXPECT_FALSE(fs::exists(d + "/" + std::to_string(k) + "/images.txt")) << "an earlier model " << k << " survived";
  }
}

TEST_F(BadInput, Eval) {
  const std::string models = "-q models --model DIR/scene/truth --reference DIR/scene/truth ";
  Expect("eval", "models --model DIR/missing --reference DIR/scene/truth", 1, {"DIR/missing"});
  Expect("eval", "models --model DIR/empty --reference DIR/scene/truth", 1, {"DIR/empty"});
  Expect("eval", "models --model DIR/scene/truth --reference DIR/out/plots", 1, {"DIR/out/plots"});
  Expect("eval", "models --model DIR/other --reference DIR/scene/truth", 1, {"no image names in common"});
  // Outputs over an input (a file of the reference model) or over each other.
  Expect("eval", models + "--json DIR/scene/truth/images.txt", 2, {"DIR/scene/truth/images.txt", "input"});
  Expect("eval", models + "--json DIR/out/report.json --csv DIR/out/report.json", 2, {"same file"});
  Expect("eval", models + "--json DIR/file/eval.json", 1, {"--json", "DIR/file/eval.json"});
  Expect("eval", models + "--plots DIR/file", 1, {"DIR/file"});
  for (const char* bad : {"nan", "-1", "0", "1e308"}) Expect("eval", models + "--max-center-error " + bad, 2, {"--max-center-error"});
  Expect("eval", models + "--align nope", 2, {"--align"});
  const std::string matches = "-q matches --matches DIR/board/matches.bin --gt DIR/board ";
  for (const char* file : {"empty", "random", "truncated_matches.txt", "missing"}) {
    Expect("eval", std::string("matches --matches DIR/") + file + " --gt DIR/board", 1, {file});
    Expect("eval", matches + "--geometries DIR/" + file, 1, {file});
  }
  Expect("eval", matches + "--json DIR/board/matches.bin", 2, {"same file"});
  Expect("eval", matches + "--json DIR/board/gt/images.txt", 2, {"DIR/board/gt/images.txt", "input"});
  Expect("eval", "matches --matches DIR/board/matches.bin --gt DIR/missing", 1, {"DIR/missing"});
  Expect("eval", "matches --matches DIR/board/matches.bin --gt DIR/scene", 1, {"DIR/scene"});
  Expect("eval", matches + "--colmap-db DIR/random", 2, {"--matches", "--colmap-db"});
  for (const auto& [flag, bad] : std::vector<std::pair<std::string, std::string>>{
           {"--max-error-px", "nan"}, {"--max-error-px", "0"}, {"--visibility-tolerance", "1"}, {"--threads", "-1"}}) {
    Expect("eval", matches + flag + " " + bad, 2, {flag});
  }
}

// Outputs into a read-only folder holding an earlier run's files: refused
// with the path named, the earlier files untouched, no temporary file. Root
// writes into a folder of mode 555 anyway, so as root the tools run as
// nobody (setpriv), for whom the folder is read-only; the suite's folder is
// 755 and its files 644, so they can read their inputs.
TEST_F(BadInput, ReadOnlyOutputFolder) {
  const std::string& d = *dir_;
  ASSERT_EQ(RunCommand("mkdir -p " + d + "/ro/model && cp " + d + "/scene/truth/* " + d + "/ro/model/ && echo earlier > " +
                       d + "/ro/g.txt && echo earlier > " + d + "/ro/problem.txt && chmod -R a+rX " + d +
                       " && chmod 555 " + d + "/ro " + d + "/ro/model").exit_code, 0);
  const std::string runner = geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups " : "";
  // The folder really is read-only for whoever runs the tools.
  ASSERT_NE(RunCommand(runner + "touch " + d + "/ro/probe").exit_code, 0);
  const std::string cams = " --cameras DIR/scene/cameras.txt";
  Expect("essential", "--matches DIR/scene/matches.txt" + cams + " --out DIR/ro/g.txt", 1, {"DIR/ro/g.txt"}, runner,
         "ro");
  Expect("triangulate", "--model DIR/scene/poses_only --matches DIR/scene/matches.txt --out DIR/ro/model", 1,
         {"DIR/ro/model"}, runner, "ro");
  Expect("pnp", "--correspondences DIR/scene/correspondences.txt" + cams + " --out DIR/ro/poses.txt", 1,
         {"DIR/ro/poses.txt"}, runner, "ro");
  Expect("bundle", DataPath("bal/dubrovnik-3-7-pre.txt") + " DIR/ro/problem.txt", 1, {"DIR/ro/problem.txt"}, runner,
         "ro");
  Expect("match", "--features DIR/board/matches.bin --out DIR/ro/m.bin", 1, {"DIR/ro/m.bin"}, runner, "ro");
  Expect("eval", "-q models --model DIR/scene/truth --reference DIR/scene/truth --json DIR/ro/e.json", 1,
         {"DIR/ro/e.json"}, runner, "ro");
  Expect("model", "convert DIR/scene/truth DIR/ro/model --format bin", 1, {"DIR/ro/model"}, runner,
         "ro");
  ASSERT_EQ(RunCommand("chmod 755 " + d + "/ro " + d + "/ro/model").exit_code, 0);
}

}  // namespace
}  // namespace mvg
