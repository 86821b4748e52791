// Progress and summaries on stderr, silenced by --quiet.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace mvg {

// Process-wide verbosity: 0 quiet, 1 normal (default), 2 verbose.
void SetVerbosity(int verbosity);
int Verbosity();

// printf-style message to stderr when Verbosity() >= level.
void Log(int level, const char* format, ...) __attribute__((format(printf, 2, 3)));

// "[i/n] label" lines on stderr, at most a few per second, plus the last one.
class Progress {
 public:
  Progress(std::string label, size_t total);
  void Update(size_t done);
  void Finish();

 private:
  std::string label_;
  size_t total_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_;
  bool finished_ = false;
};

}  // namespace mvg
