#include "lib/util/text.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lib/util/atomic_file.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

TEST(Text, FormatDoubleRoundTripsEveryBit) {
  auto rng = test::TestRng();
  for (int i = 0; i < 10000; ++i) {
    const int exponent = int(rng() % 200) - 100;  // gcc's order (tests/test_util.h)
    const double value = std::ldexp(test::Uniform(rng, -1, 1), exponent);
    EXPECT_EQ(std::strtod(FormatDouble(value).c_str(), nullptr), value);
  }
}

TEST(Text, StrictNumbers) {
  const std::string path = test::MakeTempDir() + "/f.txt";
  test::WriteFile(path, "# comment\n\n  1 2.5 abc\n");
  TextReader reader(path);
  std::vector<std::string> tokens;
  ASSERT_TRUE(reader.NextTokens(&tokens));
  EXPECT_EQ(reader.line_number(), 3);
  EXPECT_EQ(reader.ToUint(tokens[0], "a"), 1u);
  EXPECT_EQ(reader.ToDouble(tokens[1], "b"), 2.5);
  EXPECT_THROW(reader.ToDouble(tokens[2], "c"), ParseError);
  EXPECT_THROW(reader.ToDouble("1.5x", "c"), ParseError);
  EXPECT_THROW(reader.ToDouble("nan", "c"), ParseError);
  EXPECT_THROW(reader.ToDouble("-inf", "c"), ParseError);
  EXPECT_THROW(reader.ToDouble("", "c"), ParseError);
  EXPECT_THROW(reader.ToUint("-1", "c"), ParseError);
  EXPECT_THROW(reader.ToInt("99999999999999999999999", "c"), ParseError);
  try {
    reader.ToDouble("zz", "FIELD");
  } catch (const ParseError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":3: FIELD is not a number: 'zz'");
  }
  EXPECT_FALSE(reader.NextTokens(&tokens));
}

TEST(AtomicFile, UncommittedWriteLeavesTargetUntouched) {
  const std::string dir = test::MakeTempDir();
  const std::string path = dir + "/out.txt";
  test::WriteFile(path, "old");
  {
    AtomicFile file(path);
    file.stream() << "new but abandoned";
  }
  EXPECT_EQ(test::ReadFile(path), "old");
  EXPECT_EQ(test::RunCommand("ls " + dir).out, "out.txt\n");  // No temporary left behind.
  std::string error;
  ASSERT_TRUE(WriteFileAtomic(path, "new", &error)) << error;
  EXPECT_EQ(test::ReadFile(path), "new");
  EXPECT_FALSE(WriteFileAtomic(dir + "/no/such/dir/x", "x", &error));
  EXPECT_NE(error.find("no/such/dir"), std::string::npos);
}

}  // namespace
}  // namespace mvg
