// The parsers of option values: the first byte picks one, the rest is the
// value (a board spec, an image size, a number list, a camera model and its
// params separated by a newline).
#include "fuzz/fuzz_util.h"
#include "lib/calib/target.h"
#include "tools/tool_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string value = mvg::fuzz::AsString(data + 1, size - 1);
  std::string error;
  try {
    switch (data[0] % 4) {
      case 0: {
        mvg::ParseTargetSpec(value, &error);
        break;
      }
      case 1: {
        uint64_t width = 0, height = 0;
        mvg::ParseImageSize(value, "--image-size", &width, &height);
        break;
      }
      case 2: {
        mvg::ParseNumberList(value, "--camera-params");
        break;
      }
      default: {
        const size_t newline = value.find('\n');
        const std::string model = value.substr(0, newline);
        const std::string params = newline == std::string::npos ? "" : value.substr(newline + 1);
        mvg::CameraFromFlags(model, params, 640, 480);
        break;
      }
    }
  } catch (const mvg::ToolError&) {
    // The expected refusal of a bad value.
  }
  return 0;
}
