// PNG output shared by the tools that write pictures (mvg-render's images,
// mvg-calibrate's plots): OpenCV encodes, the bytes are written atomically
// (temporary file renamed into place, STYLE.md), so an existing file is
// never left half-written.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mvg {

// `image` is 8-bit grey or BGR (OpenCV order). `params` are imencode's
// (e.g. {cv::IMWRITE_PNG_COMPRESSION, 3}); empty keeps OpenCV's defaults.
// On failure returns false with `error` naming the file.
bool WritePngAtomic(const std::string& path, const cv::Mat& image, std::string* error,
                    const std::vector<int>& params = {});

}  // namespace mvg
