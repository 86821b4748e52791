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

// Images over this many pixels (134 megapixels) are refused before they are
// decoded: a PNG of zeros under 1 MB can claim 30000x30000 pixels, and
// decoding it took mvg-match 3.3 GB and over a minute (#16).
constexpr uint64_t kMaxImagePixels = uint64_t(1) << 27;
// Empty when the PNG or JPEG header of `path` claims at most kMaxImagePixels
// pixels (or is not readable: the decoder then says why), else
// "FILE: WxH pixels, more than ...". Call it before decoding.
std::string CheckImagePixels(const std::string& path);
// The same for an image in memory (a glTF's embedded texture), named `name`
// in the message; here an image that is neither PNG nor JPEG is refused too
// ("NAME: neither a PNG nor a JPEG file").
std::string CheckImageInMemory(const unsigned char* bytes, size_t size, const std::string& name, uint64_t max_pixels);

}  // namespace mvg
