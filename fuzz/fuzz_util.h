// Shared by the libFuzzer targets (fuzz/README in docs/reliability.md): the
// readers take paths, so each input is written to a scratch file first.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace mvg::fuzz {

// This process's scratch folder, on tmpfs when /dev/shm exists.
inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    std::string base = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : (getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    std::string pattern = base + "/mvg-fuzz-XXXXXX";
    if (!mkdtemp(pattern.data())) std::abort();
    return pattern;
  }();
  return dir;
}

// Writes `content` to ScratchDir()/name and returns the path.
inline std::string WriteScratch(const std::string& name, const std::string& content) {
  const std::string path = ScratchDir() + "/" + name;
  FILE* file = std::fopen(path.c_str(), "wb");
  if (!file) std::abort();
  if (!content.empty() && std::fwrite(content.data(), 1, content.size(), file) != content.size()) std::abort();
  std::fclose(file);
  return path;
}

// The parts of a multi-file input, separated by kSeparator (how the seed
// script joins a COLMAP model's three files); missing parts are empty.
constexpr const char kSeparator[] = "\n@@@@mvg-fuzz@@@@\n";
inline std::vector<std::string> SplitParts(const uint8_t* data, size_t size, size_t n) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::string separator = kSeparator;
  std::vector<std::string> parts;
  size_t start = 0;
  while (parts.size() + 1 < n) {
    const size_t at = input.find(separator, start);
    if (at == std::string::npos) break;
    parts.push_back(input.substr(start, at - start));
    start = at + separator.size();
  }
  parts.push_back(input.substr(start));
  parts.resize(n);
  return parts;
}

inline std::string AsString(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace mvg::fuzz
