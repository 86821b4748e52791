// lib/util/atomic_file: output transactions and the interrupt cleanup.
#include "lib/util/atomic_file.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <functional>

#include "tests/test_util.h"

namespace mvg {
namespace {

using test::MakeTempDir;
using test::ReadFile;
using test::WriteFile;

bool Exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

size_t NumFilesIn(const std::string& dir) {
  size_t n = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) n += entry.is_regular_file();
  return n;
}

TEST(OutputTransaction, CommitRenamesEverythingTogether) {
  const std::string dir = MakeTempDir();
  WriteFile(dir + "/a", "old a");
  WriteFile(dir + "/stale", "old");
  std::string error;
  {
    OutputTransaction outputs;
    ASSERT_TRUE(WriteFileAtomic(dir + "/a", "new a", &error)) << error;
    ASSERT_TRUE(WriteFileAtomic(dir + "/b", "new b", &error)) << error;
    RemoveOutputOnCommit(dir + "/stale");
    // Staged only: the old file is still in place, the new one readable.
    EXPECT_EQ(ReadFile(dir + "/a"), "old a");
    EXPECT_FALSE(Exists(dir + "/b"));
    EXPECT_TRUE(Exists(dir + "/stale"));
    EXPECT_EQ(ReadFile(PathToRead(dir + "/b")), "new b");
    EXPECT_EQ(PathToRead(dir + "/c"), dir + "/c");
    ASSERT_TRUE(outputs.Commit(&error)) << error;
  }
  EXPECT_EQ(ReadFile(dir + "/a"), "new a");
  EXPECT_EQ(ReadFile(dir + "/b"), "new b");
  EXPECT_FALSE(Exists(dir + "/stale"));
  EXPECT_EQ(NumFilesIn(dir), 2u);
}

TEST(OutputTransaction, WithoutCommitNothingChanges) {
  const std::string dir = MakeTempDir();
  WriteFile(dir + "/a", "old a");
  std::string error;
  {
    OutputTransaction outputs;
    ASSERT_TRUE(WriteFileAtomic(dir + "/a", "new a", &error)) << error;
    ASSERT_TRUE(WriteFileAtomic(dir + "/b", "new b", &error)) << error;
    RemoveOutputOnCommit(dir + "/a");
  }
  EXPECT_EQ(ReadFile(dir + "/a"), "old a");
  EXPECT_EQ(NumFilesIn(dir), 1u);
  // Without a transaction a write lands at once.
  ASSERT_TRUE(WriteFileAtomic(dir + "/b", "b", &error)) << error;
  EXPECT_EQ(ReadFile(dir + "/b"), "b");
}

// An output given an input's path (#16: mvg-eval --json gt/images.txt, mvg-sfm
// --log matches.bin replaced the input) or two outputs given one path: the
// transaction refuses to commit, and nothing changes.
TEST(OutputTransaction, RefusesToReplaceAnInputOrWriteOneFileTwice) {
  const std::string dir = MakeTempDir();
  WriteFile(dir + "/input", "input");
  WriteFile(dir + "/other", "other");
  std::string error, content;
  {
    OutputTransaction outputs;
    ASSERT_TRUE(ReadFileToString(dir + "/input", &content, &error)) << error;
    ASSERT_TRUE(WriteFileAtomic(dir + "/new", "new", &error)) << error;
    EXPECT_EQ(outputs.Conflict(), "");
    // Another spelling of the input's path, through a symbolic link.
    std::filesystem::create_symlink(dir + "/input", dir + "/link");
    ASSERT_TRUE(WriteFileAtomic(dir + "/link", "replaced", &error)) << error;
    EXPECT_NE(outputs.Conflict().find("is an input of this run (" + dir + "/input)"), std::string::npos)
        << outputs.Conflict();
    EXPECT_FALSE(outputs.Commit(&error));
    EXPECT_NE(error.find(dir + "/link"), std::string::npos) << error;
  }
  EXPECT_EQ(ReadFile(dir + "/input"), "input");
  EXPECT_FALSE(Exists(dir + "/new"));
  std::filesystem::remove(dir + "/link");
  EXPECT_EQ(NumFilesIn(dir), 2u);  // input and other: no temporary file left
  {
    OutputTransaction outputs;
    ASSERT_TRUE(WriteFileAtomic(dir + "/out", "first", &error)) << error;
    ASSERT_TRUE(WriteFileAtomic(dir + "/./out", "second", &error)) << error;
    EXPECT_NE(outputs.Conflict().find("two outputs of this run are the same file: " + dir + "/./out"),
              std::string::npos) << outputs.Conflict();
    EXPECT_FALSE(outputs.Commit(&error));
  }
  EXPECT_FALSE(Exists(dir + "/out"));
  // Reading without a transaction notes nothing: a later one may write it.
  ASSERT_TRUE(ReadFileToString(dir + "/other", &content, &error)) << error;
  {
    OutputTransaction outputs;
    ASSERT_TRUE(WriteFileAtomic(dir + "/other", "new other", &error)) << error;
    ASSERT_TRUE(outputs.Commit(&error)) << error;
  }
  EXPECT_EQ(ReadFile(dir + "/other"), "new other");
}

TEST(OutputTransaction, AFailedWriteNamesTheFile) {
  const std::string dir = MakeTempDir();
  WriteFile(dir + "/file", "");
  std::string error;
  OutputTransaction outputs;
  EXPECT_FALSE(WriteFileAtomic(dir + "/file/sub", "x", &error));
  EXPECT_NE(error.find(dir + "/file/sub"), std::string::npos) << error;
}

// Runs `child` in a forked process (which then exits 0 unless `child` ended
// it) and returns that process's exit status; -1 if it died by a signal.
int ExitStatusOfChild(const std::function<void()>& child) {
  const pid_t pid = fork();
  if (pid < 0) return -2;
  if (pid == 0) {
    child();
    _exit(0);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -2;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A child process with a half-written file, a staged transaction and a
// registered temporary folder is sent `signal_number`: it must exit 128 +
// signal and leave only the earlier file.
void ExpectSignalCleansUp(int signal_number) {
  const std::string dir = MakeTempDir();
  WriteFile(dir + "/out", "earlier");
  const int status = ExitStatusOfChild([&] {
    InstallInterruptCleanup();
    std::string error;
    OutputTransaction outputs;
    WriteFileAtomic(dir + "/out", "staged", &error);
    AtomicFile half(dir + "/half");
    half.stream() << "half written";
    half.stream().flush();
    const std::string folder = dir + "/folder.tmp";
    mkdir(folder.c_str(), 0755);
    mkdir((folder + "/sub").c_str(), 0755);
    WriteFile(folder + "/sub/x", "x");
    RegisterTempFolder(folder);
    kill(getpid(), signal_number);
  });
  EXPECT_EQ(status, 128 + signal_number);
  EXPECT_EQ(ReadFile(dir + "/out"), "earlier");
  EXPECT_FALSE(Exists(dir + "/folder.tmp"));
  EXPECT_EQ(NumFilesIn(dir), 1u);
}

TEST(InterruptCleanup, SigtermRemovesTemporariesAndExits143) { ExpectSignalCleansUp(SIGTERM); }
TEST(InterruptCleanup, SigintRemovesTemporariesAndExits130) { ExpectSignalCleansUp(SIGINT); }

// A signal during the renames of a commit is held until they are done: the
// outputs are all new, and the process then exits 128 + signal.
TEST(InterruptCleanup, ASignalDuringTheCommitWaitsForIt) {
  const std::string dir = MakeTempDir();
  const int status = ExitStatusOfChild([&] {
    InstallInterruptCleanup();
    WithInterruptsHeld([&] {
      kill(getpid(), SIGTERM);
      WriteFile(dir + "/after-signal", "written while held");
    });
    _exit(0);  // not reached: the held signal exits right after
  });
  EXPECT_EQ(status, 143);
  EXPECT_EQ(ReadFile(dir + "/after-signal"), "written while held");
}

// Once a tool's transaction has committed, the run is complete: a later signal does
// not turn it into an interrupted one (exit 143 would claim that nothing
// changed, but the outputs are new). The CI once caught mvg-pnp exiting 143
// with its new outputs in place after a SIGTERM right at the end of its run.
TEST(InterruptCleanup, ASignalAfterTheCommitLeavesTheRunComplete) {
  const std::string dir = MakeTempDir();
  WriteFile(dir + "/out", "earlier");
  const int status = ExitStatusOfChild([&] {
    InstallInterruptCleanup();
    std::string error;
    {
      OutputTransaction outputs;
      WriteFileAtomic(dir + "/out", "new", &error);
      if (!outputs.Commit(&error, OutputTransaction::AfterCommit::kHoldInterruptsUntilExit)) _exit(1);
    }
    kill(getpid(), SIGTERM);
    kill(getpid(), SIGINT);
  });
  EXPECT_EQ(status, 0);
  EXPECT_EQ(ReadFile(dir + "/out"), "new");
}

}  // namespace
}  // namespace mvg
