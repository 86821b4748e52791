// What every mvg tool shares, kept free of CLI11 and nlohmann/json so that
// their slow headers stay in one translation unit per tool.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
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

// Runs `check` (an options struct's Check(), which throws
// std::invalid_argument "SomeOptions: field must ... (got value)") and turns
// its exception into a ToolError "--flag: field must ... (got value)", the
// flag looked up by the field name in `flag_of_field` (the message as it is
// when the field has no flag: a programmer error).
void CheckOptions(const std::function<void()>& check, const std::map<std::string, std::string>& flag_of_field);

}  // namespace mvg
