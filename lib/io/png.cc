#include "lib/io/png.h"

#include <opencv2/imgcodecs.hpp>

#include "lib/util/atomic_file.h"

namespace mvg {

bool WritePngAtomic(const std::string& path, const cv::Mat& image, std::string* error,
                    const std::vector<int>& params) {
  std::vector<uchar> bytes;
  if (image.empty() || !cv::imencode(".png", image, bytes, params)) {
    *error = "cannot encode PNG for " + path;
    return false;
  }
  return WriteFileAtomic(path, std::string(bytes.begin(), bytes.end()), error);
}

}  // namespace mvg
