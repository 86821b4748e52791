#include "lib/io/image_header.h"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

#include "lib/util/atomic_file.h"

namespace mvg {
namespace {

// TIFF reader over the EXIF APP1 payload (after "Exif\0\0").
class Tiff {
 public:
  explicit Tiff(const std::vector<uint8_t>& data) : data_(data) {}
  bool Valid() const { return data_.size() >= 8 && (data_[0] == 'I' || data_[0] == 'M'); }
  bool little() const { return data_[0] == 'I'; }
  bool U16(size_t at, uint32_t* v) const {
    if (at + 2 > data_.size()) return false;
    *v = little() ? data_[at] | data_[at + 1] << 8 : data_[at] << 8 | data_[at + 1];
    return true;
  }
  bool U32(size_t at, uint32_t* v) const {
    uint32_t a, b;
    if (!U16(at, &a) || !U16(at + 2, &b)) return false;
    *v = little() ? (b << 16 | a) : (a << 16 | b);
    return true;
  }
  // The value of `tag` in the IFD at `ifd` as a number (SHORT, LONG,
  // RATIONAL); false when absent or of another type.
  bool Find(size_t ifd, uint32_t tag, double* value) const {
    uint32_t count;
    if (!U16(ifd, &count)) return false;
    for (uint32_t i = 0; i < count; ++i) {
      const size_t entry = ifd + 2 + 12 * i;
      uint32_t t, type, n, v;
      if (!U16(entry, &t) || !U16(entry + 2, &type) || !U32(entry + 4, &n)) return false;
      if (t != tag) continue;
      if (type == 3 && U16(entry + 8, &v)) return *value = v, true;
      if (type == 4 && U32(entry + 8, &v)) return *value = v, true;
      uint32_t offset, num, den;
      if ((type == 5 || type == 10) && U32(entry + 8, &offset) && U32(offset, &num) && U32(offset + 4, &den) && den) {
        return *value = static_cast<double>(num) / den, true;
      }
      return false;
    }
    return false;
  }

 private:
  const std::vector<uint8_t>& data_;
};

double ExifFocalLengthPx(const std::vector<uint8_t>& tiff_bytes, uint64_t width, uint64_t height) {
  const Tiff tiff(tiff_bytes);
  uint32_t ifd0;
  if (!tiff.Valid() || !tiff.U32(4, &ifd0)) return 0;
  double exif_offset = 0;
  if (!tiff.Find(ifd0, 0x8769, &exif_offset)) return 0;
  const size_t exif = static_cast<size_t>(exif_offset);
  double focal_mm = 0, xres = 0, unit = 2, pixel_x = 0, f35 = 0;
  if (tiff.Find(exif, 0x920A, &focal_mm) && focal_mm > 0 && tiff.Find(exif, 0xA20E, &xres) && xres > 0) {
    tiff.Find(exif, 0xA210, &unit);
    const double mm_per_unit = unit == 3 ? 10.0 : unit == 4 ? 1.0 : 25.4;  // cm, mm, else inch.
    double f_px = focal_mm * xres / mm_per_unit;
    if (tiff.Find(exif, 0xA002, &pixel_x) && pixel_x > 0) f_px *= static_cast<double>(width) / pixel_x;
    // FocalPlaneXResolution is often given for the sensor's full
    // resolution in a rotated image; only plausible values are kept.
    if (f_px > 0.1 * std::max(width, height) && f_px < 20.0 * std::max(width, height)) return f_px;
  }
  if (tiff.Find(exif, 0xA405, &f35) && f35 > 0) return f35 / 36.0 * static_cast<double>(std::max(width, height));
  return 0;
}

}  // namespace

namespace {
bool ReadImageHeaderFrom(std::istream& in, const std::string& path, ImageHeader* header, std::string* error) {
  *header = ImageHeader();
  auto byte = [&](size_t n) {
    std::vector<uint8_t> v(n);
    in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n));
    if (static_cast<size_t>(in.gcount()) != n) v.clear();
    return v;
  };
  const std::vector<uint8_t> magic = byte(8);
  if (magic.size() == 8 && magic[0] == 0x89 && magic[1] == 'P' && magic[2] == 'N' && magic[3] == 'G') {
    const std::vector<uint8_t> ihdr = byte(16);  // length, "IHDR", width, height
    if (ihdr.size() != 16 || ihdr[4] != 'I' || ihdr[5] != 'H') return *error = path + ": truncated PNG header", false;
    auto be32 = [&](size_t at) {
      return static_cast<uint64_t>(ihdr[at]) << 24 | ihdr[at + 1] << 16 | ihdr[at + 2] << 8 | ihdr[at + 3];
    };
    header->width = be32(8);
    header->height = be32(12);
    return true;
  }
  if (magic.size() < 2 || magic[0] != 0xFF || magic[1] != 0xD8) {
    return *error = path + ": neither a PNG nor a JPEG file", false;
  }
  in.seekg(2);
  std::vector<uint8_t> exif;
  while (true) {
    const std::vector<uint8_t> marker = byte(4);
    if (marker.size() != 4 || marker[0] != 0xFF) return *error = path + ": JPEG without a frame header", false;
    const size_t length = static_cast<size_t>(marker[2] << 8 | marker[3]);
    if (length < 2) return *error = path + ": bad JPEG segment length", false;
    const uint8_t type = marker[1];
    const bool sof = type >= 0xC0 && type <= 0xCF && type != 0xC4 && type != 0xC8 && type != 0xCC;
    std::vector<uint8_t> segment = byte(length - 2);
    if (segment.size() != length - 2) return *error = path + ": truncated JPEG segment", false;
    if (type == 0xE1 && exif.empty() && segment.size() > 6 && std::equal(segment.begin(), segment.begin() + 4, "Exif")) {
      exif.assign(segment.begin() + 6, segment.end());
    }
    if (sof) {
      if (segment.size() < 5) return *error = path + ": truncated JPEG frame header", false;
      header->height = static_cast<uint64_t>(segment[1] << 8 | segment[2]);
      header->width = static_cast<uint64_t>(segment[3] << 8 | segment[4]);
      break;
    }
  }
  if (header->width == 0 || header->height == 0) return *error = path + ": image size 0", false;
  if (!exif.empty()) header->exif_focal_length_px = ExifFocalLengthPx(exif, header->width, header->height);
  return true;
}

std::string TooManyPixels(const ImageHeader& header, const std::string& name, uint64_t max_pixels) {
  // Overflow-free: width and height are 32-bit in PNG and 16-bit in JPEG.
  if (header.width > max_pixels || header.height > max_pixels || header.width * header.height > max_pixels) {
    return name + ": " + std::to_string(header.width) + "x" + std::to_string(header.height) + " pixels, more than the " +
           std::to_string(max_pixels / 1000000) + " megapixels an image may have";
  }
  return "";
}
}  // namespace

bool ReadImageHeader(const std::string& path, ImageHeader* header, std::string* error) {
  NoteInputFile(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) return *header = ImageHeader(), *error = path + ": cannot open", false;
  return ReadImageHeaderFrom(in, path, header, error);
}

std::string CheckImagePixels(const std::string& path) {
  ImageHeader header;
  std::string error;
  if (!ReadImageHeader(path, &header, &error)) return "";
  return TooManyPixels(header, path, kMaxImagePixels);
}

std::string CheckImageInMemory(const unsigned char* bytes, size_t size, const std::string& name, uint64_t max_pixels) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(bytes), size));
  ImageHeader header;
  std::string error;
  if (!ReadImageHeaderFrom(in, name, &header, &error)) return error;
  if (bytes[0] == 0x89) {
    // Every PNG chunk within the image: stb_image grows its buffer to a
    // chunk's claimed length before reading it (fuzz_gltf: a 256x256 texture
    // whose chunk claimed 2^31 bytes allocated 2 GB).
    for (size_t at = 8; at + 12 <= size;) {
      const uint64_t length = uint64_t(bytes[at]) << 24 | bytes[at + 1] << 16 | bytes[at + 2] << 8 | bytes[at + 3];
      const std::string type(reinterpret_cast<const char*>(bytes + at + 4), 4);
      if (length > size - at - 12) {
        return name + ": PNG chunk " + type + " at byte " + std::to_string(at) + " claims " + std::to_string(length) +
               " bytes, past the end of the image (" + std::to_string(size) + " bytes)";
      }
      if (type == "IEND") break;
      at += 12 + length;
    }
  }
  return TooManyPixels(header, name, max_pixels);
}

}  // namespace mvg
