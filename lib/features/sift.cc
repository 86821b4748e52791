#include "lib/features/sift.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <dirent.h>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "lib/io/image_header.h"

namespace mvg {
namespace {

constexpr double kPi = 3.14159265358979323846;
// xy_mvg = xy_opencv_sift + this: +0.5 for the pixel convention, -0.25 for
// OpenCV 4.6's upsampled first octave (see ExtractSift).
constexpr double kOpenCvToMvgShift = 0.5 - 0.25;

// OpenCV packs the octave into the low byte of KeyPoint::octave as a signed
// 8-bit value (-1 for the upsampled first octave).
int KeypointOctave(const cv::KeyPoint& keypoint) {
  int octave = keypoint.octave & 255;
  return octave < 128 ? octave : octave - 256;
}

bool IsImageExtension(std::string name) {
  const size_t dot = name.rfind('.');
  if (dot == std::string::npos) return false;
  std::string ext = name.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const char* const kExtensions[] = {"jpg", "jpeg", "png", "tif", "tiff", "bmp", "pgm", "ppm", "pbm",
                                            "pnm", "webp", "jp2", "exr", "hdr", "pfm", "sr", "ras"};
  for (const char* known : kExtensions) {
    if (ext == known) return true;
  }
  return false;
}

}  // namespace

void SiftOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("SiftOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (max_num_features < 1) fail("max_num_features must be >= 1", max_num_features);
  if (max_image_size < 16) fail("max_image_size must be >= 16", max_image_size);
  if (num_octaves < 1) fail("num_octaves must be >= 1", num_octaves);
  if (octave_resolution < 1 || octave_resolution > 20) fail("octave_resolution must be in [1, 20]", octave_resolution);
  if (!(peak_threshold > 0) || !std::isfinite(peak_threshold)) fail("peak_threshold must be > 0", peak_threshold);
  if (!(edge_threshold > 1) || !std::isfinite(edge_threshold)) fail("edge_threshold must be > 1", edge_threshold);
}

void SetOpenCvSingleThreaded() { cv::setNumThreads(1); }

bool ReadGreyImage(const std::string& path, GreyImage* image, std::string* error) {
  *error = CheckImagePixels(path);
  if (!error->empty()) return false;
  cv::Mat grey;
  try {
    grey = cv::imread(path, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    *error = path + ": not a readable image (" + e.what() + ")";
    return false;
  }
  if (grey.empty() || grey.cols == 0 || grey.rows == 0) {
    *error = path + ": not a readable image (missing, empty, corrupt or an unknown format)";
    return false;
  }
  if (grey.type() != CV_8UC1) grey.convertTo(grey, CV_8UC1);
  image->width = grey.cols;
  image->height = grey.rows;
  image->pixels.resize(static_cast<size_t>(grey.cols) * grey.rows);
  for (int r = 0; r < grey.rows; ++r) {
    std::copy(grey.ptr<uint8_t>(r), grey.ptr<uint8_t>(r) + grey.cols, image->pixels.data() + static_cast<size_t>(r) * grey.cols);
  }
  return true;
}

std::vector<uint8_t> RootSiftToUint8(const float* descriptors, size_t num_rows) {
  constexpr int kDim = 128;
  std::vector<uint8_t> out(num_rows * kDim);
  for (size_t r = 0; r < num_rows; ++r) {
    const float* row = descriptors + r * kDim;
    double l1 = 0;
    for (int c = 0; c < kDim; ++c) l1 += std::abs(row[c]);
    for (int c = 0; c < kDim; ++c) {
      // COLMAP: L1-normalize, sqrt (so the L2 norm is 1), then
      // min(255, round(512 x)) in float.
      const float root = l1 > 0 ? static_cast<float>(std::sqrt(std::abs(row[c]) / l1)) : 0.0f;
      out[r * kDim + c] = static_cast<uint8_t>(std::min(255.0f, std::round(512.0f * root)));
    }
  }
  return out;
}

void ExtractSift(const GreyImage& image, const SiftOptions& options, ImageKeypoints* keypoints) {
  options.Check();
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<size_t>(image.width) * image.height) {
    throw std::invalid_argument("ExtractSift: image of " + std::to_string(image.width) + "x" +
                                std::to_string(image.height) + " with " + std::to_string(image.pixels.size()) +
                                " pixels");
  }
  const cv::Mat full(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.pixels.data()));
  cv::Mat input = full;
  double scale_x = 1, scale_y = 1;
  const int max_side = std::max(image.width, image.height);
  if (max_side > options.max_image_size) {
    // COLMAP: the larger side becomes max_image_size, the other rounds.
    const double s = static_cast<double>(options.max_image_size) / max_side;
    const int w = std::max(1, static_cast<int>(std::lround(image.width * s)));
    const int h = std::max(1, static_cast<int>(std::lround(image.height * s)));
    cv::resize(full, input, cv::Size(w, h), 0, 0, cv::INTER_AREA);
    scale_x = static_cast<double>(image.width) / w;
    scale_y = static_cast<double>(image.height) / h;
  }

  const double contrast_threshold = 2 * options.peak_threshold * options.octave_resolution;
  // OpenCV keeps the strongest max_num_features (by response) before it
  // computes descriptors, which saves describing the rest; the octave filter
  // below runs on those.
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(options.max_num_features, options.octave_resolution, contrast_threshold,
                                            options.edge_threshold);
  std::vector<cv::KeyPoint> detected;
  cv::Mat descriptors;
  if (options.upright) {
    sift->detect(input, detected);
  } else {
    sift->detectAndCompute(input, cv::noArray(), detected, descriptors);
  }

  // Keep the first num_octaves octaves, then at most max_num_features (OpenCV
  // may keep more on a tie in response; ties by detection order, which OpenCV
  // sorts by position).
  std::vector<int> kept;
  for (int i = 0; i < static_cast<int>(detected.size()); ++i) {
    if (KeypointOctave(detected[i]) < -1 + options.num_octaves) kept.push_back(i);
  }
  if (options.upright) {
    // One keypoint per location: OpenCV repeats a location for each
    // orientation peak.
    for (int i : kept) detected[i].angle = 0;
    std::vector<int> unique;
    for (int i : kept) {
      if (!unique.empty()) {
        const cv::KeyPoint& a = detected[unique.back()];
        const cv::KeyPoint& b = detected[i];
        if (a.pt == b.pt && a.size == b.size && a.octave == b.octave) {
          if (b.response > a.response) unique.back() = i;
          continue;
        }
      }
      unique.push_back(i);
    }
    kept.swap(unique);
  }
  if (static_cast<int>(kept.size()) > options.max_num_features) {
    std::stable_sort(kept.begin(), kept.end(),
                     [&](int a, int b) { return detected[a].response > detected[b].response; });
    kept.resize(options.max_num_features);
  }
  if (options.upright) {
    std::vector<cv::KeyPoint> chosen;
    for (int i : kept) chosen.push_back(detected[i]);
    // compute() may drop keypoints it cannot describe; it keeps the order.
    sift->compute(input, chosen, descriptors);
    detected.swap(chosen);
    kept.resize(detected.size());
    std::iota(kept.begin(), kept.end(), 0);
  }

  // Sorted by position (y, x), then scale and orientation: an order that does
  // not depend on OpenCV internals.
  auto xy_of = [&](int i) {
    return std::array<double, 4>{detected[i].pt.y, detected[i].pt.x, detected[i].size, detected[i].angle};
  };
  std::stable_sort(kept.begin(), kept.end(), [&](int a, int b) { return xy_of(a) < xy_of(b); });

  keypoints->has_shape = true;
  keypoints->descriptor_dim = 128;
  keypoints->keypoints.resize(kept.size());
  std::vector<float> rows(kept.size() * 128);
  for (size_t k = 0; k < kept.size(); ++k) {
    const cv::KeyPoint& cv_keypoint = detected[kept[k]];
    Keypoint& keypoint = keypoints->keypoints[k];
    // OpenCV's first pixel centre is (0, 0); ours is (0.5, 0.5). OpenCV 4.6
    // also reports positions as the index in its 2x-upsampled first octave
    // divided by 2, and that octave's pixel centres sit at 2 x + 0.5 (a
    // half-pixel-centred resize): 0.25 px off its own convention (OpenCV 4.8
    // added enable_precise_upscale for this). Test Sift.PixelConventionIsColmaps.
    // Downsized images scale positions about the corner (COLMAP's convention).
    keypoint.xy = Eigen::Vector2d((cv_keypoint.pt.x + kOpenCvToMvgShift) * scale_x,
                                  (cv_keypoint.pt.y + kOpenCvToMvgShift) * scale_y);
    keypoint.scale = 0.5 * cv_keypoint.size * 0.5 * (scale_x + scale_y);
    double angle = options.upright ? 0.0 : cv_keypoint.angle * kPi / 180.0;
    if (angle >= 2 * kPi) angle -= 2 * kPi;
    keypoint.orientation = angle;
    const float* row = descriptors.ptr<float>(kept[k]);
    std::copy(row, row + 128, rows.data() + k * 128);
  }
  keypoints->descriptors = RootSiftToUint8(rows.data(), kept.size());
}

std::vector<std::string> ListImageFiles(const std::string& dir) {
  std::vector<std::string> names;
  DIR* handle = opendir(dir.c_str());
  if (handle == nullptr) return names;
  while (const dirent* entry = readdir(handle)) {
    const std::string name = entry->d_name;
    if (name == "." || name == ".." || !IsImageExtension(name)) continue;
    if (entry->d_type == DT_DIR) continue;
    names.push_back(name);
  }
  closedir(handle);
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<ExtractedImage> ExtractImages(const std::string& dir, const std::vector<std::string>& names,
                                          const SiftOptions& options, int threads,
                                          const ProgressCallback& progress) {
  options.Check();
  SetOpenCvSingleThreaded();
  std::vector<ExtractedImage> images(names.size());
  ParallelFor(
      names.size(), threads,
      [&](size_t i) {
        ExtractedImage& out = images[i];
        out.name = names[i];
        out.keypoints.image_id = static_cast<image_t>(i + 1);
        out.keypoints.name = names[i];
        if (names[i].find_first_of(" \t\r\n") != std::string::npos) {
          out.error = dir + "/" + names[i] + ": the name has whitespace (the matches format forbids it)";
          return;
        }
        GreyImage grey;
        if (!ReadGreyImage(dir + "/" + names[i], &grey, &out.error)) return;
        out.width = grey.width;
        out.height = grey.height;
        ExtractSift(grey, options, &out.keypoints);
        out.ok = true;
      },
      progress);
  return images;
}

}  // namespace mvg
