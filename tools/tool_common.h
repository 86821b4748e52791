// What every mvg tool shares, kept free of CLI11 and nlohmann/json so that
// their slow headers stay in one translation unit per tool.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "lib/camera/camera.h"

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

// Thrown for a bad option value found after parsing (an options struct's
// Check(), a flag combination); main prints "error: <what>" and exits 2.
class UsageError : public ToolError {
 public:
  using ToolError::ToolError;
};

// Runs `body`, the tool's work; turns ToolError and any other exception into
// "error: ..." (and "hint: ...") on stderr and exit code 1. The outputs
// written by `body` (through lib/util/atomic_file) are one OutputTransaction:
// renamed into place together when it returns 0, discarded otherwise.
// SIGINT/SIGTERM during it remove every temporary output and exit 130/143
// (InstallInterruptCleanup).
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
// Fails (UsageError) when two of the named paths are the same file, e.g.
// an output over one of the inputs (mvg-essential --out replaced its own
// --matches, #16) or two outputs on one file. Empty paths are skipped.
void RequireDistinctFiles(const std::vector<std::pair<std::string, std::string>>& flag_and_path);
// Creates the folder (and its parents) if missing.
void EnsureDir(const std::string& path);
// Before the work: the folder of the output file `path` exists or is created
// now, and `path` is not a folder; else a ToolError naming the flag (an
// unwritable output used to surface only after minutes of work). Empty
// paths are skipped.
void PrepareOutputFile(const std::string& flag, const std::string& path);

// The value parsers of the shared vocabulary (docs/cli.md); each fails with a
// ToolError that starts with the flag and quotes the value.
// --image-size: "WxH", both in [1, 65536].
void ParseImageSize(const std::string& text, const std::string& flag, uint64_t* width, uint64_t* height);
// A comma-separated list of finite numbers ("800,320,240").
std::vector<double> ParseNumberList(const std::string& text, const std::string& flag);
// --camera-model NAME and --camera-params p1,p2,... (COLMAP names and
// parameter order): the camera, checked by Camera::Validate. Without params:
// focal length 0.9 * width (58 degrees horizontal field of view), principal
// point at the centre, no distortion. With params and width == 0: the size is
// twice the principal point.
Camera CameraFromFlags(const std::string& model_name, const std::string& params, uint64_t width, uint64_t height);

// Fails unless a COLMAP model (Reconstruction) and a matches file
// (FeatureMatches) share an image name: a model of another scene used to run
// and write a result with nothing of the matches in it (#16).
template <typename Model, typename Matches>
void RequireSharedImageNames(const Model& model, const Matches& matches, const std::string& model_path,
                             const std::string& matches_path) {
  std::map<std::string, int> names;
  for (const auto& entry : model.images) names[entry.second.name] = 1;
  for (const auto& entry : matches.images) {
    if (names.count(entry.second.name)) return;
  }
  throw ToolError("the model " + model_path + " (" + std::to_string(model.images.size()) +
                  " images) and the matches " + matches_path + " (" + std::to_string(matches.images.size()) +
                  " images) share no image name");
}

// Runs `check` (an options struct's Check(), which throws
// std::invalid_argument "SomeOptions: field must ... (got value)") and turns
// its exception into a UsageError "--flag: field must ... (got value)", the
// flag looked up by the field name in `flag_of_field` (the message as it is
// when the field has no flag: a programmer error).
void CheckOptions(const std::function<void()>& check, const std::map<std::string, std::string>& flag_of_field);

}  // namespace mvg
