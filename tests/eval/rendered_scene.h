// A small rendered scene shared by the tests of one binary: mvg-render's
// courtyard, rendered once per process into the build's temp area.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <map>
#include <string>

#include "tests/test_util.h"

namespace mvg::test {

// `views` views of `trajectory` at WxH; rendered on first use (a few
// seconds), the folder returned by later calls with the same arguments.
inline std::string RenderedScene(const std::string& trajectory = "forward", int views = 6,
                                 const std::string& size = "320x240") {
  static std::map<std::string, std::string> rendered;
  const std::string key = trajectory + "_" + std::to_string(views) + "_" + size;
  const auto it = rendered.find(key);
  if (it != rendered.end()) return it->second;
  // Not MakeTempDir(): that folder is the running test's and is emptied by
  // its next call; these live for the whole process.
  const char* base = std::getenv("TMPDIR");
  const std::string dir =
      std::string(base ? base : "/tmp") + "/mvg_test." + std::to_string(getpid()) + ".scenes/" + key;
  RunCommand("rm -rf '" + dir + "' && mkdir -p '" + dir + "'");
  const CommandResult result =
      RunCommand(ToolPath("render") + " --trajectory " + trajectory + " --views " + std::to_string(views) +
                 " --image-size " + size + " --seed 5 --texture-size 512 --supersample 1 --quiet --out " + dir);
  EXPECT_EQ(result.exit_code, 0) << result.err;
  rendered[key] = dir;
  return dir;
}

}  // namespace mvg::test
