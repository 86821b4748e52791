#include "lib/features/sift.h"

#include <algorithm>
#include <array>
#include <functional>
#include <limits>
#include <map>
#include <tuple>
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

// COLMAP 3.8's choice of keypoints (sift.cc, ExtractSiftFeaturesCPU): a
// location (position, scale, octave; OpenCV repeats it for each orientation
// peak) counts once; DoG levels are kept whole from the coarsest down until
// more than max_num_features locations are kept (the level that crosses the
// limit is kept whole, so a few more than the limit are usual), and each
// location keeps its first max_num_orientations orientations (one, at angle 0,
// when upright). Keeping the largest scales, not OpenCV's strongest
// responses, is what makes the features repeatable across wide baselines:
// OpenCV's retainBest keeps mostly the upsampled first octave (73% of the
// Lund door's keypoints against COLMAP's 22%). Octaves from num_octaves on
// are dropped first. Returns indices into `detected` in detection order.
std::vector<int> SelectLikeColmap(const std::vector<cv::KeyPoint>& detected, const SiftOptions& options) {
  struct Location {
    int level = 0;  // octave * 256 + layer: larger is coarser.
    std::vector<int> keypoints;
  };
  std::vector<Location> locations;
  std::map<std::tuple<float, float, float, int>, size_t> location_of;
  for (int i = 0; i < static_cast<int>(detected.size()); ++i) {
    const cv::KeyPoint& k = detected[i];
    const int octave = KeypointOctave(k);
    if (octave >= -1 + options.num_octaves) continue;
    const auto key = std::make_tuple(k.pt.x, k.pt.y, k.size, k.octave & 0xffff);
    const auto [it, inserted] = location_of.emplace(key, locations.size());
    if (inserted) locations.push_back({octave * 256 + ((k.octave >> 8) & 255), {}});
    locations[it->second].keypoints.push_back(i);
  }
  std::map<int, size_t, std::greater<int>> locations_per_level;
  for (const Location& location : locations) ++locations_per_level[location.level];
  int finest_level_kept = std::numeric_limits<int>::min();
  size_t total = 0;
  for (const auto& [level, count] : locations_per_level) {
    total += count;
    finest_level_kept = level;
    if (total > static_cast<size_t>(options.max_num_features)) break;
  }
  const size_t orientations = options.upright ? 1 : static_cast<size_t>(options.max_num_orientations);
  std::vector<int> kept;
  for (const Location& location : locations) {
    if (location.level < finest_level_kept) continue;
    for (size_t o = 0; o < location.keypoints.size() && o < orientations; ++o) kept.push_back(location.keypoints[o]);
  }
  std::sort(kept.begin(), kept.end());
  return kept;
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
  if (max_num_orientations < 1) fail("max_num_orientations must be >= 1", max_num_orientations);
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

  // OpenCV rejects an interpolated DoG extremum when |D| x nOctaveLayers <
  // contrastThreshold (D on [0, 1] intensities); VLFeat, which COLMAP calls
  // with peak_threshold, when |D| < peak_threshold. So contrastThreshold =
  // peak x octave_resolution. (The factor 2 used before halved the keypoints
  // of textured renders against COLMAP's: 3848 against 6576 per 640x480 view.)
  const double contrast_threshold = options.peak_threshold * options.octave_resolution;
  // Every keypoint is detected (nfeatures 0) and chosen below as COLMAP does;
  // descriptors are computed for the chosen ones only.
  cv::Ptr<cv::SIFT> sift =
      cv::SIFT::create(0, options.octave_resolution, contrast_threshold, options.edge_threshold);
  std::vector<cv::KeyPoint> detected;
  sift->detect(input, detected);
  const std::vector<int> kept = SelectLikeColmap(detected, options);
  std::vector<cv::KeyPoint> chosen;
  chosen.reserve(kept.size());
  for (int i : kept) {
    chosen.push_back(detected[i]);
    if (options.upright) chosen.back().angle = 0;
  }
  cv::Mat descriptors;
  // compute() may drop keypoints it cannot describe; it keeps the order.
  if (!chosen.empty()) sift->compute(input, chosen, descriptors);
  detected.swap(chosen);
  std::vector<int> order(detected.size());
  std::iota(order.begin(), order.end(), 0);

  // Sorted by position (y, x), then scale and orientation: an order that does
  // not depend on OpenCV internals.
  auto xy_of = [&](int i) {
    return std::array<double, 4>{detected[i].pt.y, detected[i].pt.x, detected[i].size, detected[i].angle};
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return xy_of(a) < xy_of(b); });

  keypoints->has_shape = true;
  keypoints->descriptor_dim = 128;
  keypoints->keypoints.resize(order.size());
  std::vector<float> rows(order.size() * 128);
  for (size_t k = 0; k < order.size(); ++k) {
    const cv::KeyPoint& cv_keypoint = detected[order[k]];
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
    const float* row = descriptors.ptr<float>(order[k]);
    std::copy(row, row + 128, rows.data() + k * 128);
  }
  keypoints->descriptors = RootSiftToUint8(rows.data(), order.size());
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
