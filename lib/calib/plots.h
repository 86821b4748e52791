// Calibration pictures, as PNG (OpenCV drawing; no Python needed).
#pragma once

#include <string>
#include <vector>

#include "lib/calib/calibrate.h"

namespace mvg {

// Residual vectors over the image: each corner's residual (observed to
// projected), magnified by a stated factor so the largest inlier residual is
// about 4% of the image width, one colour per view, rejected corners as red
// crosses; a caption states the factor, the RMS and the counts.
bool WriteResidualPlot(const std::string& path, const std::vector<CalibrationView>& views,
                       const CalibrationResult& result, std::string* error);

// The model's displacement field over the image: at each grid pixel x, an
// arrow from the undistorted pinhole position K * ray(x) to x, true length
// (in pixels) unless a stated magnification is needed to see it, over a
// heat map of the displacement magnitude with labelled contours.
bool WriteDistortionPlot(const std::string& path, const Camera& camera, std::string* error);

}  // namespace mvg
