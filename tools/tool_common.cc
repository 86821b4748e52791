#include "tools/tool_common.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <sstream>

#include "lib/util/atomic_file.h"

namespace mvg {
namespace {
std::string g_command_line;

// Every tool cleans up on SIGINT/SIGTERM from before main (RunTool installs
// it again, for tools that do not link this file's static initializers).
[[maybe_unused]] const bool g_interrupt_cleanup = [] {
  InstallInterruptCleanup();
  return true;
}();
}

int RunTool(const std::function<int()>& body) {
  InstallInterruptCleanup();
  try {
    // Every output of the run is renamed into place together once the work
    // succeeded, or none is (an unwritable second output leaves the first
    // one's earlier version, and an interrupt leaves all of them, as before).
    OutputTransaction outputs;
    const int status = body();
    // An output given an input's path, or two outputs given one path: a
    // usage error, and nothing is written (the run's other outputs stay
    // temporary and are removed).
    if (status == 0) {
      const std::string conflict = outputs.Conflict();
      if (!conflict.empty()) throw UsageError(conflict);
    }
    std::string error;
    if (status == 0 && !outputs.Commit(&error, OutputTransaction::AfterCommit::kHoldInterruptsUntilExit)) {
      throw ToolError(error);
    }
    return status;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    if (!e.hint().empty()) std::fprintf(stderr, "hint: %s\n", e.hint().c_str());
    return 2;
  } catch (const ToolError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    if (!e.hint().empty()) std::fprintf(stderr, "hint: %s\n", e.hint().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  }
  return 1;
}

void SetCommandLine(int argc, char** argv) {
  g_command_line.clear();
  for (int i = 0; i < argc; ++i) {
    if (i) g_command_line += ' ';
    g_command_line += argv[i];
  }
}

const std::string& CommandLine() { return g_command_line; }

std::string WrittenBy(const std::string& tool) {
  return tool + " " + MVG_VERSION + ": " + g_command_line;
}

bool IsDir(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool IsFile(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

void RequireFile(const std::string& path, const std::string& what) {
  if (!IsFile(path)) throw ToolError(what + " does not exist or is not a file: " + path);
}

void RequireDir(const std::string& path, const std::string& what) {
  if (!IsDir(path)) throw ToolError(what + " does not exist or is not a folder: " + path);
}

void RequireDistinctFiles(const std::vector<std::pair<std::string, std::string>>& flag_and_path) {
  std::vector<std::pair<std::string, std::string>> seen;  // canonical path, flag
  for (const auto& [flag, path] : flag_and_path) {
    if (path.empty()) continue;
    std::error_code error;
    const std::string canonical = std::filesystem::weakly_canonical(path, error).string();
    for (const auto& [other_canonical, other_flag] : seen) {
      if (!error && canonical == other_canonical) {
        throw UsageError(flag + " and " + other_flag + " are the same file: " + path);
      }
    }
    seen.emplace_back(canonical, flag);
  }
}

void EnsureDir(const std::string& path) {
  if (path.empty() || IsDir(path)) return;
  const size_t slash = path.find_last_of('/', path.size() > 1 ? path.size() - 2 : 0);
  if (slash != std::string::npos && slash > 0) EnsureDir(path.substr(0, slash));
  if (mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    throw ToolError("cannot create folder " + path + ": " + std::strerror(errno));
  }
}

void PrepareOutputFile(const std::string& flag, const std::string& path) {
  if (path.empty()) return;
  if (IsDir(path)) throw ToolError(flag + " is a folder, not a file: " + path);
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos || slash == 0) return;
  const std::string folder = path.substr(0, slash);
  try {
    EnsureDir(folder);
  } catch (const ToolError& e) {
    throw ToolError(flag + " " + path + ": " + e.what());
  }
  if (!IsDir(folder)) throw ToolError(flag + " " + path + ": " + folder + " is not a folder");
}

void ParseImageSize(const std::string& text, const std::string& flag, uint64_t* width, uint64_t* height) {
  unsigned long long w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%llu%c%llu%c", &w, &x, &h, &extra) != 3 || x != 'x' || text[0] == '-' ||
      text.find('-') != std::string::npos || w == 0 || h == 0 || w > 65536 || h > 65536) {
    throw ToolError(flag + " must be WxH (e.g. 640x480): '" + text + "'");
  }
  *width = w;
  *height = h;
}

std::vector<double> ParseNumberList(const std::string& text, const std::string& flag) {
  std::vector<double> values;
  std::string item;
  std::stringstream stream(text);
  while (std::getline(stream, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v)) {
      throw ToolError(flag + " is not a comma-separated list of numbers: '" + text + "'");
    }
    values.push_back(v);
  }
  if (values.empty()) throw ToolError(flag + " is not a comma-separated list of numbers: '" + text + "'");
  return values;
}

Camera CameraFromFlags(const std::string& model_name, const std::string& params, uint64_t width, uint64_t height) {
  const std::optional<CameraModelId> model_id = CameraModelIdFromName(model_name);
  if (!model_id) throw ToolError("--camera-model: unknown model '" + model_name + "'", "one of " + AllCameraModelNames());
  Camera camera;
  if (params.empty()) {
    camera = Camera::CreateDefault(1, *model_id, 0.9 * static_cast<double>(width), width, height);
  } else {
    const std::vector<double> values = ParseNumberList(params, "--camera-params");
    if (static_cast<int>(values.size()) != NumParamsOfModel(*model_id)) {
      throw ToolError("--camera-params: " + model_name + " takes " + std::to_string(NumParamsOfModel(*model_id)) +
                      " params (" + ParamsInfoOfModel(*model_id) + "), got " + std::to_string(values.size()) + ": '" +
                      params + "'");
    }
    camera = Camera::Create(1, *model_id, std::max<uint64_t>(width, 1), std::max<uint64_t>(height, 1), values);
    if (width == 0) {
      camera.width = static_cast<uint64_t>(std::llround(2 * camera.PrincipalPointX()));
      camera.height = static_cast<uint64_t>(std::llround(2 * camera.PrincipalPointY()));
    }
  }
  const std::string problem = camera.Validate();
  if (!problem.empty()) throw ToolError("--camera-params: " + model_name + " '" + params + "': " + problem);
  return camera;
}

namespace {
// The options structs of lib/ format values with std::to_string, which
// prints 1e308 as a 309-digit number and 0.001 as 0.001000; the message
// names them as %g does ("got 1e+308", "got -1").
std::string ReadableNumbers(const std::string& what) {
  std::string out;
  size_t i = 0;
  while (i < what.size()) {
    // A run of digits, a '.', exactly six digits: std::to_string's double.
    size_t start = i, j = i;
    if (what[j] == '-') ++j;
    const size_t digits = j;
    while (j < what.size() && std::isdigit(static_cast<unsigned char>(what[j]))) ++j;
    size_t k = j;
    if (j > digits && k < what.size() && what[k] == '.') {
      ++k;
      const size_t decimals = k;
      while (k < what.size() && std::isdigit(static_cast<unsigned char>(what[k]))) ++k;
      if (k - decimals == 6) {
        char buffer[32];
        std::snprintf(buffer, sizeof(buffer), "%g", std::strtod(what.substr(start, k - start).c_str(), nullptr));
        out += buffer;
        i = k;
        continue;
      }
    }
    // Not one: copy this character (and the digits after it) as they are.
    const size_t next = std::max(j, start + 1);
    out.append(what, start, next - start);
    i = next;
  }
  return out;
}
}  // namespace

void CheckOptions(const std::function<void()>& check, const std::map<std::string, std::string>& flag_of_field) {
  try {
    check();
  } catch (const std::invalid_argument& e) {
    // "SomeOptions: field must ...": the field is the word after the colon.
    const std::string what = ReadableNumbers(e.what());
    const size_t colon = what.find(": ");
    const std::string rest = colon == std::string::npos ? what : what.substr(colon + 2);
    const auto it = flag_of_field.find(rest.substr(0, rest.find(' ')));
    if (it == flag_of_field.end()) throw;
    throw UsageError(it->second + ": " + rest);
  }
}

}  // namespace mvg
