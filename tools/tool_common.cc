#include "tools/tool_common.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>

namespace mvg {
namespace {
std::string g_command_line;
}

int RunTool(const std::function<int()>& body) {
  try {
    return body();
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

void EnsureDir(const std::string& path) {
  if (path.empty() || IsDir(path)) return;
  const size_t slash = path.find_last_of('/', path.size() > 1 ? path.size() - 2 : 0);
  if (slash != std::string::npos && slash > 0) EnsureDir(path.substr(0, slash));
  if (mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    throw ToolError("cannot create folder " + path + ": " + std::strerror(errno));
  }
}

}  // namespace mvg
