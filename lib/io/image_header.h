// The size of a PNG or JPEG image and, for JPEG, the focal length recorded
// in its EXIF data, read from the file's header without decoding pixels.
// Used to make initial cameras for structure from motion.
#pragma once

#include <cstdint>
#include <string>

namespace mvg {

struct ImageHeader {
  uint64_t width = 0;
  uint64_t height = 0;
  // EXIF focal length in pixels when the file has one that converts to
  // pixels, else 0: FocalLength (mm) with FocalPlaneXResolution (pixels per
  // FocalPlaneResolutionUnit) scaled from PixelXDimension to `width`; else
  // FocalLengthIn35mmFilm: f35 / 36 mm * max(width, height) (the 35 mm
  // frame's long side is 36 mm).
  double exif_focal_length_px = 0;
};

// False with "FILE: what" for files that are neither PNG nor JPEG or whose
// header is truncated. Broken EXIF data is ignored (no focal length).
bool ReadImageHeader(const std::string& path, ImageHeader* header, std::string* error);

}  // namespace mvg
