// Interrupts (#16): SIGINT or SIGTERM at a random moment of a real run of a
// tool leaves every earlier output byte for byte as it was, no temporary
// file behind, and the tool exits 130 (SIGINT) or 143 (SIGTERM).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/reliability/snapshot.h"
#include "tests/test_util.h"

extern char** environ;

namespace mvg {
namespace {

namespace fs = std::filesystem;
using test::DataPath;
using test::MakeTempDir;
using test::ReadFile;
using test::Snapshot;
using test::RunCommand;
using test::ToolPath;


std::vector<std::string> TempFilesIn(const std::string& dir) {
  std::vector<std::string> temps;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.path().filename().string().find(".tmp.") != std::string::npos) temps.push_back(entry.path().string());
  }
  return temps;
}

struct Run {
  bool exited = false;
  int exit_code = -1;
  int signal = 0;  // the signal that killed it (exit by a signal is a failure)
  double seconds = 0;
};

// Runs the tool (`args` split on spaces) and, after `delay_s`, sends it
// `signal_number` unless it already finished.
Run RunAndKill(const std::string& tool, const std::string& args, double delay_s, int signal_number) {
  std::vector<std::string> words{ToolPath(tool)};
  std::istringstream stream(args);
  for (std::string word; stream >> word;) words.push_back(word);
  std::vector<char*> argv;
  for (std::string& word : words) argv.push_back(word.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const auto start = std::chrono::steady_clock::now();
  Run run;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) return run;
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  bool done = false;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < delay_s) {
    if (waitpid(pid, &status, WNOHANG) == pid) {
      done = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (!done) {
    if (delay_s >= 0) kill(pid, signal_number);
    waitpid(pid, &status, 0);
  }
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.exited = WIFEXITED(status);
  run.exit_code = run.exited ? WEXITSTATUS(status) : -1;
  run.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  return run;
}

// A tool writing into `outputs` (files or folders inside `dir`): one complete
// run of `first_args` makes the earlier outputs; then runs of `second_args`
// (different outputs) are interrupted at random moments. Each interrupted
// run must leave the earlier outputs exactly, no temporary file, and exit
// 128 + signal; a run that finished first must have exited 0.
void ExpectInterruptsLeaveEarlierOutputs(const std::string& tool, const std::string& dir,
                                         const std::string& first_args, const std::string& second_args,
                                         int tries) {
  RunCommand("rm -rf " + dir + "/out && mkdir -p " + dir + "/out");
  const auto first = RunCommand(ToolPath(tool) + " " + first_args);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const auto earlier = Snapshot(dir + "/out");
  ASSERT_FALSE(earlier.empty());
  ASSERT_EQ(RunCommand("rm -rf " + dir + "/earlier && cp -a " + dir + "/out " + dir + "/earlier").exit_code, 0);
  // How long a complete second run takes, to spread the kills over it.
  const Run complete = RunAndKill(tool, second_args, 1e9, SIGTERM);
  ASSERT_TRUE(complete.exited && complete.exit_code == 0) << tool << " " << second_args;
  ASSERT_NE(Snapshot(dir + "/out"), earlier) << "the second run must change the outputs";
  std::mt19937_64 rng = test::TestRng();
  int interrupted = 0;
  for (int t = 0; t < tries; ++t) {
    ASSERT_EQ(RunCommand("rm -rf " + dir + "/out && cp -a " + dir + "/earlier " + dir + "/out").exit_code, 0);
    const int signal_number = t % 2 == 0 ? SIGTERM : SIGINT;
    const double delay_s = test::Uniform(rng, 0.02, 0.9 * complete.seconds);
    const Run run = RunAndKill(tool, second_args, delay_s, signal_number);
    SCOPED_TRACE(tool + " " + (signal_number == SIGTERM ? "SIGTERM" : "SIGINT") + " after " +
                 std::to_string(delay_s) + " s of " + std::to_string(complete.seconds));
    EXPECT_TRUE(TempFilesIn(dir).empty()) << TempFilesIn(dir).front();
    if (run.exited && run.exit_code == 0) continue;  // finished before the signal
    ++interrupted;
    // Exit 128 + signal from the handler; or, when the signal came while the
    // process was still being loaded (before any static initializer of ours
    // ran), death by that signal, which a shell reports as 128 + signal too.
    if (run.exited) {
      EXPECT_EQ(run.exit_code, 128 + signal_number);
    } else {
      EXPECT_EQ(run.signal, signal_number);
    }
    EXPECT_TRUE(Snapshot(dir + "/out") == earlier) << "earlier outputs changed";
  }
  std::printf("%s: %d of %d runs interrupted (a complete run: %.2f s)\n", tool.c_str(), interrupted, tries,
              complete.seconds);
  // A run shorter than the process start-up cannot be caught mid-way.
  if (complete.seconds > 0.3) {
    EXPECT_GE(interrupted, 1);
  }
}

TEST(Interrupts, RenderLeavesTheEarlierDataset) {
  const std::string dir = MakeTempDir();
  const std::string common = "--scene builtin --views 4 --min-overlap 0 --image-size 160x120 --triangles 20000 --texture-size 256 "
                             "--points-per-view 200 -q --out " + dir + "/out";
  ExpectInterruptsLeaveEarlierOutputs("render", dir, common + " --seed 1", common + " --seed 2 --noise-grey-levels 2", 3);
}

TEST(Interrupts, CalibrateLeavesTheEarlierCameraReportAndPlots) {
  const std::string dir = MakeTempDir();
  ASSERT_EQ(RunCommand(ToolPath("render") + " --scene builtin:chessboard --board chessboard:9x6:0.03 --views 5 "
                       "--image-size 320x240 -q --out " + dir + "/calib").exit_code, 0);
  const std::string common = "--images " + dir + "/calib/images --board chessboard:9x6:0.03 --threads 1 -q "
                             "--report " + dir + "/out/report.json --plots " + dir + "/out/plots --out " +
                             dir + "/out/cameras.txt";
  ExpectInterruptsLeaveEarlierOutputs("calibrate", dir, common + " --camera-model PINHOLE",
                                      common + " --camera-model OPENCV", 3);
}

TEST(Interrupts, BundleLeavesTheEarlierModelAndReport) {
  const std::string dir = MakeTempDir();
  const std::string common = DataPath("bal/ladybug-49-1800-pre.txt") + " " + dir +
                             "/out/problem.txt --threads 1 -q --report " + dir + "/out/report.json";
  ExpectInterruptsLeaveEarlierOutputs("bundle", dir, common + " --max-iterations 1",
                                      common + " --max-iterations 20", 3);
}

// The two-view tools and mvg-model on a synthetic scene (twoview-synth).
TEST(Interrupts, TwoViewToolsAndModelLeaveTheirEarlierOutputs) {
  const std::string dir = MakeTempDir();
  const std::string scene = dir + "/scene";
  ASSERT_EQ(RunCommand(std::string(MVG_BIN_DIR) + "/twoview-synth generate " + scene + " --images 8 --points 400")
                .exit_code, 0);
  const std::string cams = " --cameras " + scene + "/cameras.txt";
  ExpectInterruptsLeaveEarlierOutputs("essential", dir,
                                      "-q --threads 1 --matches " + scene + "/matches.txt" + cams + " --out " + dir +
                                          "/out/g.txt --max-error-px 1",
                                      "-q --threads 1 --matches " + scene + "/matches.txt" + cams + " --out " + dir +
                                          "/out/g.txt --max-error-px 3",
                                      3);
  ExpectInterruptsLeaveEarlierOutputs("triangulate", dir,
                                      "-q --threads 1 --model " + scene + "/poses_only --matches " + scene +
                                          "/matches.txt --out " + dir + "/out/model --max-error-px 1",
                                      "-q --threads 1 --model " + scene + "/poses_only --matches " + scene +
                                          "/matches.txt --out " + dir + "/out/model --max-error-px 4",
                                      4);
  ExpectInterruptsLeaveEarlierOutputs("pnp", dir,
                                      "-q --threads 1 --correspondences " + scene + "/correspondences.txt" + cams +
                                          " --out " + dir + "/out/poses.txt --max-error-px 1",
                                      "-q --threads 1 --correspondences " + scene + "/correspondences.txt" + cams +
                                          " --out " + dir + "/out/poses.txt --max-error-px 4",
                                      4);
  ExpectInterruptsLeaveEarlierOutputs("model", dir, "convert " + scene + "/truth " + dir + "/out/m --format txt -q",
                                      "convert " + scene + "/truth " + dir + "/out/m --format bin -q", 4);
}

// mvg-match (its COLMAP database too), mvg-sfm and mvg-eval on a small
// rendered rig and the two-view rig's scene.
TEST(Interrupts, MatchSfmAndEvalLeaveTheirEarlierOutputs) {
  const std::string dir = MakeTempDir();
  ASSERT_EQ(RunCommand(ToolPath("render") + " -q --scene builtin --views 5 --min-overlap 0 --image-size 320x240 "
                       "--triangles 20000 --texture-size 256 --threads 1 --out " + dir + "/rig").exit_code, 0);
  const std::string match = "-q --threads 1 --images " + dir + "/rig/images --cameras " + dir +
                            "/rig/gt/cameras.txt --verify --geometries " + dir + "/out/g.bin --colmap-db " + dir +
                            "/out/database.db --out " + dir + "/out/m.bin";
  ExpectInterruptsLeaveEarlierOutputs("match", dir, match + " --max-features 100", match + " --max-features 2000", 3);
  ASSERT_EQ(RunCommand("cp " + dir + "/out/m.bin " + dir + "/m.bin").exit_code, 0);
  const std::string eval = "matches -q --threads 1 --matches " + dir + "/m.bin --gt " + dir + "/rig --json " + dir +
                           "/out/eval.json";
  ExpectInterruptsLeaveEarlierOutputs("eval", dir, eval + " --max-error-px 2", eval + " --max-error-px 1", 3);
  const std::string scene = dir + "/scene";
  ASSERT_EQ(RunCommand(std::string(MVG_BIN_DIR) + "/twoview-synth generate " + scene + " --images 8 --points 400")
                .exit_code, 0);
  const std::string sfm = "-q --threads 1 --matches " + scene + "/matches.txt --cameras " + scene +
                          "/cameras.txt --log " + dir + "/out/log.json --out " + dir + "/out/sparse";
  ExpectInterruptsLeaveEarlierOutputs("sfm", dir, sfm + " --format txt", sfm + " --format bin", 4);
}

}  // namespace
}  // namespace mvg
