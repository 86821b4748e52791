// End-to-end tests of mvg-model: the binary is run as a user would.
#include <gtest/gtest.h>

#include "lib/io/bal.h"
#include "lib/io/colmap_model.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

using test::RunCommand;

const std::string kLund = test::DataPath("lund_door/colmap_reference");

std::string Model() { return test::ToolPath("model"); }

TEST(MvgModel, HelpHasDescriptionOptionsAndExample) {
  const auto result = RunCommand(Model() + " --help");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("Examples:"), std::string::npos);
  EXPECT_NE(result.out.find("convert"), std::string::npos);
  const auto sub = RunCommand(Model() + " convert --help");
  EXPECT_NE(sub.out.find("--format"), std::string::npos);
  EXPECT_NE(sub.out.find("txt, bin, bal or ply"), std::string::npos);
}

TEST(MvgModel, StatsOfLundReference) {
  const auto result = RunCommand(Model() + " stats " + kLund);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("Registered images: 12\n"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("Points: 11384\n"), std::string::npos);
  EXPECT_NE(result.out.find("Mean track length: 6.441233\n"), std::string::npos);
  const auto json = RunCommand(Model() + " stats --json " + kLund);
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_NE(json.out.find("\"points3D\": 11384"), std::string::npos) << json.out;
}

TEST(MvgModel, ConvertChainIsLossless) {
  const std::string dir = test::MakeTempDir();
  ASSERT_EQ(RunCommand(Model() + " convert -q " + kLund + " " + dir + "/bin --format bin").exit_code, 0);
  ASSERT_EQ(RunCommand(Model() + " convert -q " + dir + "/bin " + dir + "/txt --format txt").exit_code, 0);
  ASSERT_EQ(RunCommand(Model() + " convert -q " + dir + "/txt " + dir + "/bin2 --format bin").exit_code, 0);
  EXPECT_EQ(test::ReadFile(dir + "/bin/images.bin"), test::ReadFile(dir + "/bin2/images.bin"));
  EXPECT_EQ(test::ReadFile(dir + "/bin/points3D.bin"), test::ReadFile(dir + "/bin2/points3D.bin"));
  // Text starts with a comment naming the tool.
  EXPECT_EQ(test::ReadFile(dir + "/txt/cameras.txt").rfind("# mvg-model ", 0), 0u);
  // PLY and BAL outputs.
  ASSERT_EQ(RunCommand(Model() + " convert -q " + kLund + " " + dir + "/cloud.ply --format ply").exit_code, 0);
  EXPECT_EQ(test::ReadFile(dir + "/cloud.ply").rfind("ply\nformat ascii 1.0\n", 0), 0u);
  ASSERT_EQ(RunCommand(Model() + " convert -q " + kLund + " " + dir + "/lund.bal --format bal").exit_code, 0);
  Reconstruction from_bal;
  std::string error;
  ASSERT_TRUE(ReadBal(dir + "/lund.bal", &from_bal, &error)) << error;
  EXPECT_EQ(from_bal.points3D.size(), 11384u);
  // A BAL file converts to a COLMAP model and checks clean.
  ASSERT_EQ(RunCommand(Model() + " convert -q " + test::DataPath("bal/dubrovnik-3-7-pre.txt") + " " + dir +
                       "/dub --format txt").exit_code, 0);
  EXPECT_EQ(RunCommand(Model() + " check " + dir + "/dub").exit_code, 0);
}

TEST(MvgModel, SameCommandGivesIdenticalBytes) {
  const std::string dir = test::MakeTempDir();
  const std::string cmd = Model() + " convert -q " + kLund + " " + dir + "/txt --format txt";
  ASSERT_EQ(RunCommand(cmd).exit_code, 0);
  const std::string first = test::ReadFile(dir + "/txt/points3D.txt");
  ASSERT_EQ(RunCommand(cmd).exit_code, 0);
  EXPECT_EQ(first, test::ReadFile(dir + "/txt/points3D.txt"));
}

TEST(MvgModel, BadInputNamesFileAndLineAndWritesNothing) {
  const std::string dir = test::MakeTempDir();
  RunCommand("mkdir -p " + dir + "/bad && cp " + kLund + "/*.txt " + dir + "/bad");
  test::WriteFile(dir + "/bad/cameras.txt", "# header\n1 SIMPLE_RADIAL 1296 1936 2435.38 648 oops -0.03\n");
  // An existing output must survive a failed conversion intact.
  ASSERT_EQ(RunCommand(Model() + " convert -q " + kLund + " " + dir + "/out --format txt").exit_code, 0);
  const std::string before = test::ReadFile(dir + "/out/cameras.txt");
  const auto result = RunCommand(Model() + " convert " + dir + "/bad " + dir + "/out --format txt");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.err.find("error: " + dir + "/bad/cameras.txt:2: camera param is not a number: 'oops'"),
            std::string::npos) << result.err;
  EXPECT_EQ(test::ReadFile(dir + "/out/cameras.txt"), before);
  EXPECT_EQ(RunCommand("ls " + dir + "/out | grep -c tmp").out, "0\n");
  // Nothing is created for a failed conversion to a new path.
  RunCommand(Model() + " convert " + dir + "/bad " + dir + "/new.ply --format ply");
  EXPECT_NE(RunCommand("test -e " + dir + "/new.ply").exit_code, 0);
  // Missing model, bad format value, missing argument.
  const auto missing = RunCommand(Model() + " stats " + dir + "/nope");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("error: model does not exist"), std::string::npos) << missing.err;
  const auto bad_format = RunCommand(Model() + " convert " + kLund + " " + dir + "/x --format obj");
  EXPECT_EQ(bad_format.exit_code, 2);
  EXPECT_NE(bad_format.err.find("obj"), std::string::npos) << bad_format.err;
  EXPECT_EQ(RunCommand(Model() + " convert " + kLund).exit_code, 2);
}

TEST(MvgModel, CheckReportsInconsistencies) {
  const std::string dir = test::MakeTempDir();
  // A text model that parses but whose camera is broken is caught by the
  // reader; an image naming a missing camera too. Check on a good model passes.
  EXPECT_EQ(RunCommand(Model() + " check " + kLund).exit_code, 0);
  RunCommand("mkdir -p " + dir + "/m && cp " + kLund + "/*.txt " + dir + "/m");
  test::WriteFile(dir + "/m/cameras.txt", "2 SIMPLE_RADIAL 1296 1936 2435.38 648 968 -0.03\n");
  const auto result = RunCommand(Model() + " check " + dir + "/m");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.err.find("images.txt:5: image 1 refers to missing camera 1"), std::string::npos) << result.err;
}

TEST(MvgModel, OutputAcceptedByColmap) {
  if (!test::HaveColmap()) GTEST_SKIP() << "colmap is not on PATH; install it with scripts/install-deps";
  const std::string dir = test::MakeTempDir();
  ASSERT_EQ(RunCommand(Model() + " convert -q " + test::DataPath("bal/dubrovnik-3-7-pre.txt") + " " + dir +
                       "/bin --format bin").exit_code, 0);
  const auto analyzer = RunCommand("colmap model_analyzer --path " + dir + "/bin");
  ASSERT_EQ(analyzer.exit_code, 0) << analyzer.err;
  EXPECT_NE((analyzer.out + analyzer.err).find("Points: 7"), std::string::npos);
}

}  // namespace
}  // namespace mvg

namespace mvg {
namespace {

// `make install PREFIX=...` is `cmake --install build --prefix ...`: every
// tool lands in PREFIX/bin and runs from there.
TEST(Install, PutsEveryToolInPrefixBin) {
  const std::string prefix = test::MakeTempDir() + "/prefix";
  const std::string build = std::string(MVG_BIN_DIR) + "/..";
  const auto result = test::RunCommand("cmake --install " + build + " --prefix " + prefix);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto tools = test::RunCommand("ls " + std::string(MVG_BIN_DIR) + " | grep '^mvg-'");
  const auto installed = test::RunCommand("ls " + prefix + "/bin");
  EXPECT_EQ(tools.out, installed.out);
  const auto version = test::RunCommand(prefix + "/bin/mvg-model --version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_EQ(version.out.rfind("mvg-model ", 0), 0u) << version.out;
}

}  // namespace
}  // namespace mvg
