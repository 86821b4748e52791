#include "lib/util/progress.h"

#include <cstdarg>
#include <cstdio>

namespace mvg {
namespace {
int g_verbosity = 1;
}

void SetVerbosity(int verbosity) { g_verbosity = verbosity; }
int Verbosity() { return g_verbosity; }

void Log(int level, const char* format, ...) {
  if (g_verbosity < level) return;
  va_list args;
  va_start(args, format);
  std::vfprintf(stderr, format, args);
  va_end(args);
}

Progress::Progress(std::string label, size_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()),
      last_(start_) {}

void Progress::Update(size_t done) {
  if (g_verbosity < 1) return;
  const auto now = std::chrono::steady_clock::now();
  if (done < total_ && now - last_ < std::chrono::milliseconds(500)) return;
  last_ = now;
  const double elapsed_s = std::chrono::duration<double>(now - start_).count();
  std::fprintf(stderr, "[%zu/%zu] %s (%.1f s)\n", done, total_, label_.c_str(), elapsed_s);
  if (done >= total_) finished_ = true;
}

void Progress::Finish() {
  if (!finished_) Update(total_);
}

}  // namespace mvg
