// Every file below a folder with its content, for "outputs unchanged" checks.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "tests/test_util.h"

namespace mvg::test {

// Relative path -> content of every regular file below `dir` (empty if it
// does not exist).
inline std::map<std::string, std::string> Snapshot(const std::string& dir) {
  std::map<std::string, std::string> files;
  if (!std::filesystem::exists(dir)) return files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) {
      files[std::filesystem::relative(entry.path(), dir).string()] = ReadFile(entry.path().string());
    }
  }
  return files;
}

}  // namespace mvg::test
