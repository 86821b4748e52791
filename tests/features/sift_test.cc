#include "lib/features/sift.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/eval/rendered_scene.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

constexpr double kPositionTolerancePx = 0.1;

GreyImage FromMat(const cv::Mat& mat) {
  GreyImage image;
  image.width = mat.cols;
  image.height = mat.rows;
  image.pixels.assign(mat.datastart, mat.dataend);
  return image;
}

// A dark Gaussian blob centred at (x0, y0) in mvg's convention: pixel
// (col, row) has its centre at (col + 0.5, row + 0.5).
cv::Mat BlobImage(int width, int height, double x0, double y0, double sigma) {
  cv::Mat image(height, width, CV_8UC1);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const double dx = col + 0.5 - x0, dy = row + 0.5 - y0;
      const double v = 230 - 200 * std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma));
      image.at<uint8_t>(row, col) = static_cast<uint8_t>(std::lround(v));
    }
  }
  return image;
}

// The blob's keypoint sits at its centre in mvg's convention: OpenCV's
// pixel convention (+0.5) and its SIFT's upsampling offset (-0.25) are both
// undone (without either the error would be 0.35 px or more).
TEST(Sift, PixelConventionIsColmaps) {
  const double x0 = 40.0, y0 = 36.0;  // A pixel corner: OpenCV would say 39.5, 35.5.
  GreyImage image = FromMat(BlobImage(80, 72, x0, y0, 4.0));
  ImageKeypoints keypoints;
  ExtractSift(image, SiftOptions(), &keypoints);
  ASSERT_FALSE(keypoints.keypoints.empty());
  double best = 1e9;
  const Keypoint* nearest = nullptr;
  for (const Keypoint& k : keypoints.keypoints) {
    const double d = (k.xy - Eigen::Vector2d(x0, y0)).norm();
    if (d < best) {
      best = d;
      nearest = &k;
    }
  }
  EXPECT_LT(best, kPositionTolerancePx);
  // The blob's sigma (4 px) is the keypoint's scale, within a scale level.
  EXPECT_GT(nearest->scale, 4.0 / std::pow(2.0, 1.0 / 3) * 0.9);
  EXPECT_LT(nearest->scale, 4.0 * std::pow(2.0, 1.0 / 3) * 1.1);
  EXPECT_TRUE(keypoints.has_shape);
  EXPECT_EQ(keypoints.descriptor_dim, 128u);
  EXPECT_EQ(keypoints.descriptors.size(), keypoints.keypoints.size() * 128);
}

// The nearest keypoint to xy of `keypoints`, or null.
const Keypoint* NearestKeypoint(const ImageKeypoints& keypoints, const Eigen::Vector2d& xy) {
  const Keypoint* nearest = nullptr;
  for (const Keypoint& k : keypoints.keypoints) {
    if (nearest == nullptr || (k.xy - xy).squaredNorm() < (nearest->xy - xy).squaredNorm()) nearest = &k;
  }
  return nearest;
}

// The pixel convention holds at every octave, the upsampled first included,
// on odd and non-square images, and for images downsized for max_image_size:
// over blobs at 16 sub-pixel positions the mean offset is within 0.03 px (a
// convention bug is 0.25 px or more; one that grows with the octave, as a
// decimation that is not exactly 2x would, shows at the coarse blobs).
TEST(Sift, PixelConventionAtEveryOctaveOddAndNonSquareSizes) {
  struct Case {
    int width, height;
    double sigma;
    int max_image_size;
  };
  const Case cases[] = {{161, 97, 1.2, 3200}, {97, 161, 2.5, 3200}, {161, 97, 5.0, 3200},
                        {163, 161, 10.0, 3200}, {323, 195, 5.0, 162}};
  for (const Case& c : cases) {
    double sum_dx = 0, sum_dy = 0, max_error = 0;
    int found = 0;
    // Positions a quarter of the blob's octave's sample spacing apart (the
    // sub-pixel fit's own error then averages out); octave -1 samples every
    // half pixel.
    const double downsizing = std::max(1.0, static_cast<double>(std::max(c.width, c.height)) / c.max_image_size);
    const double spacing = downsizing * std::pow(2.0, std::floor(std::log2(c.sigma / downsizing / 1.6)));
    for (int i = 0; i < 16; ++i) {
      const double x0 = c.width / 2.0 + 0.25 * spacing * (i % 4) + 0.1;
      const double y0 = c.height / 2.0 + 0.25 * spacing * (i / 4) - 0.2;
      ImageKeypoints keypoints;
      SiftOptions options;
      options.max_image_size = c.max_image_size;
      ExtractSift(FromMat(BlobImage(c.width, c.height, x0, y0, c.sigma)), options, &keypoints);
      const Keypoint* nearest = NearestKeypoint(keypoints, Eigen::Vector2d(x0, y0));
      if (nearest == nullptr || (nearest->xy - Eigen::Vector2d(x0, y0)).norm() > 1.0) continue;
      // The blob's own keypoint: its scale is the blob's sigma within a factor 1.5.
      if (nearest->scale < c.sigma / 1.5 || nearest->scale > c.sigma * 1.5) continue;
      ++found;
      sum_dx += nearest->xy.x() - x0;
      sum_dy += nearest->xy.y() - y0;
      max_error = std::max(max_error, (nearest->xy - Eigen::Vector2d(x0, y0)).norm());
    }
    const std::string what = std::to_string(c.width) + "x" + std::to_string(c.height) + " sigma " +
                             std::to_string(c.sigma) + " max size " + std::to_string(c.max_image_size);
    ASSERT_GE(found, 12) << what;
    EXPECT_LT(std::abs(sum_dx / found), 0.03) << what;
    EXPECT_LT(std::abs(sum_dy / found), 0.03) << what;
    EXPECT_LT(max_error, 0.1 * c.sigma) << what;
  }
}

// COLMAP's choice of keypoints: whole scale levels from the coarsest down
// until more than max_num_features locations, at most max_num_orientations
// orientations each. OpenCV's own limit (the strongest responses) keeps
// mostly the finest, upsampled octave instead, which COLMAP drops first
// (what made our Lund door model 0.17 degrees off, against 0.012 on COLMAP's
// features).
TEST(Sift, KeepsTheCoarsestLevelsLikeColmap) {
  const std::string scene = test::RenderedScene("forward", 6, "320x240");
  GreyImage image;
  std::string error;
  ASSERT_TRUE(ReadGreyImage(scene + "/images/" + ListImageFiles(scene + "/images")[1], &image, &error)) << error;
  ImageKeypoints all, few;
  SiftOptions options;
  ExtractSift(image, options, &all);
  options.max_num_features = 150;
  ExtractSift(image, options, &few);
  const auto locations = [](const ImageKeypoints& k, std::map<std::pair<double, double>, int>* orientations) {
    for (const Keypoint& p : k.keypoints) ++(*orientations)[{p.xy.x(), p.xy.y()}];
    return orientations->size();
  };
  std::map<std::pair<double, double>, int> all_orientations, few_orientations;
  const size_t num_all = locations(all, &all_orientations), num_few = locations(few, &few_orientations);
  std::printf("%zu keypoints at %zu locations; max 150: %zu at %zu locations\n", all.keypoints.size(), num_all,
              few.keypoints.size(), num_few);
  ASSERT_GT(num_all, 300u);
  EXPECT_GT(num_few, 150u);  // The level that crosses the limit is kept whole.
  EXPECT_LT(num_few, 300u);
  // Some locations have two orientations, none more.
  int max_orientations = 0;
  for (const auto& [xy, n] : all_orientations) max_orientations = std::max(max_orientations, n);
  EXPECT_EQ(max_orientations, 2);
  // The few are the coarsest: every keypoint of `all` more than a level
  // (2^(1/3), and half a level of interpolation) coarser than the finest of
  // the few is among them.
  double finest = 1e9;
  for (const Keypoint& k : few.keypoints) finest = std::min(finest, k.scale);
  EXPECT_GT(finest, 1.3) << "the finest levels should be dropped first";
  size_t coarse = 0, coarse_kept = 0;
  for (const Keypoint& k : all.keypoints) {
    if (k.scale < finest * std::pow(2.0, 1.5 / 3)) continue;
    ++coarse;
    coarse_kept += few_orientations.count({k.xy.x(), k.xy.y()});
  }
  std::printf("finest kept scale %.3f; %zu keypoints coarser than a level above it\n", finest, coarse);
  EXPECT_GT(coarse, 30u);
  EXPECT_EQ(coarse_kept, coarse);
  options = SiftOptions();
  options.max_num_orientations = 1;
  ImageKeypoints single;
  ExtractSift(image, options, &single);
  std::map<std::pair<double, double>, int> single_orientations;
  EXPECT_EQ(locations(single, &single_orientations), single.keypoints.size());
}

// Orientation turns +x towards +y (image y down): an image rotated by 90
// degrees clockwise on screen (x' = H - y, y' = x) adds pi/2 to the
// orientation of the keypoint at the moved position.
TEST(Sift, OrientationConvention) {
  const std::string scene = test::RenderedScene("forward", 6, "320x240");
  cv::Mat grey = cv::imread(scene + "/images/" + ListImageFiles(scene + "/images")[0], cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(grey.empty());
  cv::Mat rotated;
  cv::rotate(grey, rotated, cv::ROTATE_90_CLOCKWISE);
  ImageKeypoints a, b;
  SiftOptions options;
  ExtractSift(FromMat(grey), options, &a);
  ExtractSift(FromMat(rotated), options, &b);
  ASSERT_GT(a.keypoints.size(), 100u);
  size_t compared = 0, agree = 0;
  for (const Keypoint& ka : a.keypoints) {
    // Continuous coordinates: x' = H - y, y' = x.
    const Eigen::Vector2d moved(grey.rows - ka.xy.y(), ka.xy.x());
    // A location may carry several orientations: any of them may agree.
    bool found = false, agrees = false;
    for (const Keypoint& kb : b.keypoints) {
      if ((kb.xy - moved).norm() > 0.05 || std::abs(kb.scale - ka.scale) > 0.05 * ka.scale) continue;
      found = true;
      const double diff = std::remainder(kb.orientation - ka.orientation - M_PI / 2, 2 * M_PI);
      if (std::abs(diff) < 0.1) agrees = true;
    }
    compared += found;
    agree += agrees;
  }
  ASSERT_GT(compared, 50u);
  EXPECT_GT(agree, compared * 95 / 100) << agree << " of " << compared;
}

TEST(Sift, RootSiftStoredLikeColmap) {
  std::vector<float> rows(2 * 128, 0.0f);
  rows[0] = 7.0f;  // One bin: sqrt(1) = 1 -> 512, clamped to 255.
  for (int c = 0; c < 128; ++c) rows[128 + c] = 1.0f;  // Flat: sqrt(1/128) * 512 = 45.25 -> 45.
  rows[128 + 5] = 3.0f;                                 // sqrt(3/130) * 512 = 77.78 -> 78.
  const std::vector<uint8_t> stored = RootSiftToUint8(rows.data(), 2);
  EXPECT_EQ(stored[0], 255);
  EXPECT_EQ(stored[1], 0);
  EXPECT_EQ(stored[128], static_cast<uint8_t>(std::lround(512 * std::sqrt(1.0 / 130))));
  EXPECT_EQ(stored[128 + 5], 78);
}

TEST(Sift, OptionsAreChecked) {
  SiftOptions options;
  EXPECT_NO_THROW(options.Check());
  options.max_num_features = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = SiftOptions();
  options.peak_threshold = -1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = SiftOptions();
  options.edge_threshold = 1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

TEST(Sift, MaxFeaturesOctavesAndUpright) {
  const std::string scene = test::RenderedScene("forward", 6, "320x240");
  GreyImage image;
  std::string error;
  ASSERT_TRUE(ReadGreyImage(scene + "/images/" + ListImageFiles(scene + "/images")[1], &image, &error)) << error;
  ImageKeypoints all, few, coarse, upright;
  SiftOptions options;
  ExtractSift(image, options, &all);
  ASSERT_GT(all.keypoints.size(), 200u);
  options.max_num_features = 100;
  ExtractSift(image, options, &few);
  // Whole levels until more than 100 locations (KeepsTheCoarsestLevelsLikeColmap).
  EXPECT_GT(few.keypoints.size(), 100u);
  EXPECT_LT(few.keypoints.size(), all.keypoints.size());
  options = SiftOptions();
  options.num_octaves = 1;  // Only the upsampled octave: scales below 2 sigma_0.
  ExtractSift(image, options, &coarse);
  EXPECT_LT(coarse.keypoints.size(), all.keypoints.size());
  // Octave -1 has sigma 0.8 x 2^(s / 3), s < 3.5 levels.
  for (const Keypoint& k : coarse.keypoints) EXPECT_LT(k.scale, 1.85);
  options = SiftOptions();
  options.upright = true;
  ExtractSift(image, options, &upright);
  ASSERT_GT(upright.keypoints.size(), 100u);
  for (const Keypoint& k : upright.keypoints) EXPECT_EQ(k.orientation, 0.0);
  // Deterministic: the same image twice gives the same bytes.
  ImageKeypoints again;
  ExtractSift(image, SiftOptions(), &again);
  EXPECT_EQ(again.descriptors, all.descriptors);
  ASSERT_EQ(again.keypoints.size(), all.keypoints.size());
  for (size_t i = 0; i < all.keypoints.size(); ++i) EXPECT_EQ(again.keypoints[i].xy, all.keypoints[i].xy);
}

// Grey, colour and 16-bit files of the same picture give the same features;
// corrupt and empty files are skipped with their name; ids follow the
// sorted names; any thread count gives the same result.
TEST(Sift, FolderOfMixedFiles) {
  const std::string scene = test::RenderedScene("forward", 6, "320x240");
  const cv::Mat grey =
      cv::imread(scene + "/images/" + ListImageFiles(scene + "/images")[2], cv::IMREAD_GRAYSCALE);
  const std::string dir = test::MakeTempDir();
  cv::Mat colour, wide;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  grey.convertTo(wide, CV_16UC1, 257.0);
  ASSERT_TRUE(cv::imwrite(dir + "/a_grey.png", grey));
  ASSERT_TRUE(cv::imwrite(dir + "/b_colour.jpg", colour, {cv::IMWRITE_JPEG_QUALITY, 100}));
  ASSERT_TRUE(cv::imwrite(dir + "/c_colour.png", colour));
  ASSERT_TRUE(cv::imwrite(dir + "/d_wide.tif", wide));
  test::WriteFile(dir + "/e_corrupt.png", "\x89PNG\r\n\x1a\n this is not a png");
  test::WriteFile(dir + "/f_empty.jpg", "");
  test::WriteFile(dir + "/notes.txt", "not an image");
  const std::vector<std::string> names = ListImageFiles(dir);
  ASSERT_EQ(names, (std::vector<std::string>{"a_grey.png", "b_colour.jpg", "c_colour.png", "d_wide.tif",
                                             "e_corrupt.png", "f_empty.jpg"}));
  const std::vector<ExtractedImage> one = ExtractImages(dir, names, SiftOptions(), 1);
  const std::vector<ExtractedImage> two = ExtractImages(dir, names, SiftOptions(), 2);
  ASSERT_EQ(one.size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(one[i].keypoints.image_id, i + 1);
    EXPECT_EQ(one[i].ok, i < 4) << names[i];
    EXPECT_EQ(one[i].keypoints.descriptors, two[i].keypoints.descriptors);
  }
  EXPECT_NE(one[4].error.find("e_corrupt.png"), std::string::npos) << one[4].error;
  EXPECT_NE(one[5].error.find("f_empty.jpg"), std::string::npos) << one[5].error;
  EXPECT_EQ(one[0].width, grey.cols);
  EXPECT_EQ(one[0].height, grey.rows);
  // Lossless grey, colour and 16-bit files are the same picture.
  EXPECT_EQ(one[2].keypoints.descriptors, one[0].keypoints.descriptors);
  EXPECT_EQ(one[3].keypoints.descriptors, one[0].keypoints.descriptors);
  EXPECT_GT(one[1].keypoints.keypoints.size(), one[0].keypoints.keypoints.size() / 2);
}

}  // namespace
}  // namespace mvg
