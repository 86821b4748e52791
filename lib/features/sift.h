// SIFT keypoints and RootSIFT descriptors (OpenCV 4.6's SIFT) with COLMAP's
// options and storage, in mvg's pixel convention.
//
// Conventions (docs/conventions.md, docs/match.md):
// - Positions: OpenCV puts the first pixel's centre at (0, 0), mvg (COLMAP) at
//   (0.5, 0.5), and OpenCV 4.6's SIFT reports positions 0.25 px too far right
//   and down (its upsampled first octave's index / 2): xy = xy_opencv + 0.25,
//   then scaled back to the original image when it was downsized for
//   max_image_size (COLMAP's Rescale). Test Sift.PixelConventionIsColmaps.
// - Scale: the keypoint's Gaussian sigma in pixels (OpenCV's size is the
//   diameter, 2 sigma), so scale = size / 2, as COLMAP's VLFeat frames.
// - Orientation: radians in [0, 2 pi), the angle that turns +x towards +y in
//   image coordinates (y down), COLMAP's atan2(a21, a11); OpenCV's angle (in
//   degrees, "clockwise" on screen) is that same angle.
// - Descriptors: 128 floats, L1-normalized, square-rooted (RootSIFT, COLMAP's
//   L1_ROOT), stored as uint8 min(255, round(512 x)) (COLMAP's
//   FeatureDescriptorsToUnsignedByte), so a unit descriptor has norm ~512.
// Results depend on the image and the options only: OpenCV's own threads are
// not used inside (SetOpenCvSingleThreaded), keypoints are sorted.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lib/scene/features.h"
#include "lib/util/thread_pool.h"

namespace mvg {

struct SiftOptions {
  // Keypoint locations kept, >= 1: whole DoG levels from the coarsest down
  // until more than this many (COLMAP's rule; see ExtractSift).
  int max_num_features = 8192;
  // Orientations kept per location (COLMAP max_num_orientations), >= 1.
  int max_num_orientations = 2;
  // Images larger than this (either side) are downsized with area averaging
  // before extraction and keypoints scaled back (COLMAP 3200), >= 16.
  int max_image_size = 3200;
  // Octaves kept, counted from the first (the upsampled image, COLMAP's
  // first_octave -1, which OpenCV always uses), >= 1.
  int num_octaves = 4;
  // Scale levels per octave (COLMAP octave_resolution, OpenCV nOctaveLayers).
  int octave_resolution = 3;
  // DoG peak threshold on [0, 1] intensities (COLMAP 0.02 / octave_resolution;
  // OpenCV's contrastThreshold = this x octave_resolution: the same test of
  // the interpolated DoG value as VLFeat's), > 0.
  double peak_threshold = 0.02 / 3;
  // Edge rejection: ratio of principal curvatures (COLMAP, OpenCV 10), > 1.
  double edge_threshold = 10;
  // Orientation 0 for every keypoint (one descriptor per location).
  bool upright = false;

  // Throws std::invalid_argument naming the bad field and its value.
  void Check() const;
};

// An 8-bit grey image, row-major, `width` bytes a row.
struct GreyImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;
};

// Reads any image OpenCV reads (grey or colour, 8 or 16 bit: converted to
// 8-bit grey; EXIF orientation ignored, as COLMAP does). False with the
// reason when the file is unreadable or empty.
bool ReadGreyImage(const std::string& path, GreyImage* image, std::string* error);

// Extracts keypoints (has_shape, sorted by position) and RootSIFT uint8
// descriptors (descriptor_dim 128) into `keypoints`; id, camera and name are
// left as they are. A blank image gives no keypoints. Throws on bad options.
void ExtractSift(const GreyImage& image, const SiftOptions& options, ImageKeypoints* keypoints);

// OpenCV's float SIFT descriptor rows (128 each) to RootSIFT uint8 as above.
std::vector<uint8_t> RootSiftToUint8(const float* descriptors, size_t num_rows);

// Makes OpenCV run single-threaded (cv::setNumThreads(1)), process-wide: the
// parallelism is ParallelFor's over images and pairs.
void SetOpenCvSingleThreaded();

// One image of a folder.
struct ExtractedImage {
  std::string name;  // File name inside the folder.
  bool ok = false;   // False: skipped, `error` says why.
  std::string error;
  int width = 0, height = 0;
  ImageKeypoints keypoints;  // image_id set, camera_id left invalid.
};

// The image files of `dir` (not recursive; extensions OpenCV reads:
// jpg, jpeg, png, tif, tiff, bmp, pgm, ppm, pbm, pnm, webp, jp2, exr, hdr,
// pfm, sr, ras; any case), in sorted name order.
std::vector<std::string> ListImageFiles(const std::string& dir);

// Reads and extracts every named image of `dir` on `threads` threads; image
// i gets id i + 1 (so ids follow the order of `names` whether or not other
// images were skipped). Unreadable images (and names with whitespace) come
// back with ok = false and the reason.
std::vector<ExtractedImage> ExtractImages(const std::string& dir, const std::vector<std::string>& names,
                                          const SiftOptions& options, int threads,
                                          const ProgressCallback& progress = nullptr);

}  // namespace mvg
