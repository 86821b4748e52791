// What every mvg tool shares, kept free of CLI11 and nlohmann/json so that
// their slow headers stay in one translation unit per tool.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>

namespace mvg {

// Thrown by tools for bad input; main prints "error: <what>" and exits 1.
class ToolError : public std::runtime_error {
 public:
  explicit ToolError(const std::string& what, std::string hint = "")
      : std::runtime_error(what), hint_(std::move(hint)) {}
  const std::string& hint() const { return hint_; }

 private:
  std::string hint_;
};

// Runs `body`, the tool's work; turns ToolError and any other exception into
// "error: ..." (and "hint: ...") on stderr and exit code 1.
int RunTool(const std::function<int()>& body);

// The command line as one string, for "written by" comments and manifests.
void SetCommandLine(int argc, char** argv);
const std::string& CommandLine();
// "mvg-NAME 0.1.0: <command line>".
std::string WrittenBy(const std::string& tool);

// Filesystem checks that fail with a ToolError naming the path.
void RequireFile(const std::string& path, const std::string& what);
void RequireDir(const std::string& path, const std::string& what);
bool IsDir(const std::string& path);
bool IsFile(const std::string& path);
// Creates the folder (and its parents) if missing.
void EnsureDir(const std::string& path);

}  // namespace mvg
