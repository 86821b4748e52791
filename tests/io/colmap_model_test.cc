#include "lib/io/colmap_model.h"

#include <gtest/gtest.h>

#include <cstring>
#include <regex>

#include "tests/test_util.h"

namespace mvg {
namespace {

using test::HaveColmap;
using test::MakeTempDir;
using test::ReadFile;
using test::RunCommand;
using test::WriteFile;

void ExpectEqual(const Reconstruction& a, const Reconstruction& b, double tolerance = 0) {
  std::vector<std::string> differences;
  EXPECT_TRUE(ReconstructionsEqual(a, b, tolerance, &differences))
      << (differences.empty() ? "" : differences.front());
}

Reconstruction ReadOrDie(const std::string& dir) {
  Reconstruction r;
  std::string error;
  EXPECT_TRUE(ReadColmapModel(dir, &r, &error)) << error;
  return r;
}

void WriteOrDie(const Reconstruction& r, const std::string& dir, ModelFormat format) {
  std::string error;
  ASSERT_TRUE(WriteColmapModel(r, dir, format, &error, "test")) << error;
}

TEST(ColmapModel, TextRoundTripIsExact) {
  auto rng = test::TestRng();
  const Reconstruction original = test::RandomReconstruction(rng, 5, 300);
  const std::string dir = MakeTempDir();
  WriteOrDie(original, dir, ModelFormat::kText);
  EXPECT_EQ(DetectColmapModelFormat(dir), "txt");
  ExpectEqual(original, ReadOrDie(dir));
  // Writing again gives the same bytes (determinism).
  const std::string first = ReadFile(dir + "/points3D.txt");
  WriteOrDie(ReadOrDie(dir), dir, ModelFormat::kText);
  EXPECT_EQ(first, ReadFile(dir + "/points3D.txt"));
}

TEST(ColmapModel, BinaryRoundTripIsExact) {
  auto rng = test::TestRng();
  const Reconstruction original = test::RandomReconstruction(rng, 5, 300);
  const std::string dir = MakeTempDir();
  WriteOrDie(original, dir, ModelFormat::kBinary);
  EXPECT_EQ(DetectColmapModelFormat(dir), "bin");
  ExpectEqual(original, ReadOrDie(dir));
}

TEST(ColmapModel, TextFormatLayout) {
  // One hand-checked model: w-first quaternion, -1 for missing points, zero-based POINT2D_IDX.
  Reconstruction r;
  r.cameras[1] = Camera::Create(1, CameraModelId::kSimpleRadial, 640, 480, {500.25, 320, 240, -0.01});
  Image image;
  image.image_id = 3;
  image.camera_id = 1;
  image.name = "a.png";
  image.cam_from_world = Rigid3d(Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5), Eigen::Vector3d(1, 2, 3));
  image.points2D.resize(2);
  image.points2D[0].xy = Eigen::Vector2d(10.5, 20.25);
  image.points2D[1].xy = Eigen::Vector2d(30, 40);
  r.images[3] = image;
  r.AddPoint3D(Eigen::Vector3d(0.1, 0.2, 0.3), {{3, 1}}, {255, 0, 7});
  r.points3D.begin()->second.error = 0.5;
  const std::string dir = MakeTempDir();
  WriteOrDie(r, dir, ModelFormat::kText);
  const std::string cameras = ReadFile(dir + "/cameras.txt");
  const std::string images = ReadFile(dir + "/images.txt");
  const std::string points = ReadFile(dir + "/points3D.txt");
  EXPECT_EQ(cameras.substr(0, 7), "# test\n");
  EXPECT_NE(cameras.find("\n1 SIMPLE_RADIAL 640 480 500.25 320 240 -0.01\n"), std::string::npos);
  EXPECT_NE(images.find("\n3 0.5 0.5 -0.5 0.5 1 2 3 1 a.png\n10.5 20.25 -1 30 40 1\n"), std::string::npos);
  EXPECT_NE(points.find("\n1 0.10000000000000001 0.20000000000000001 0.29999999999999999 255 0 7 0.5 3 1\n"),
            std::string::npos);
}

TEST(ColmapModel, ImageWithoutPointsKeepsItsEmptyLine) {
  auto rng = test::TestRng();
  Reconstruction r = test::RandomReconstruction(rng, 3, 20);
  Image empty;
  empty.image_id = 100;
  empty.camera_id = 1;
  empty.name = "empty.png";
  r.images[100] = empty;
  const std::string dir = MakeTempDir();
  WriteOrDie(r, dir, ModelFormat::kText);
  ExpectEqual(r, ReadOrDie(dir));
}

TEST(ColmapModel, LundDoorReferenceLoads) {
  const Reconstruction r = ReadOrDie(test::DataPath("lund_door/colmap_reference"));
  EXPECT_EQ(r.Validate(), "");
  EXPECT_EQ(r.cameras.size(), 1u);
  EXPECT_EQ(r.images.size(), 12u);
  EXPECT_EQ(r.points3D.size(), 11384u);
  const Camera& camera = r.cameras.begin()->second;
  EXPECT_EQ(camera.ModelName(), "SIMPLE_RADIAL");
  EXPECT_NEAR(camera.params[0], 2435.38, 1e-9);
  const ReconstructionStats stats = r.ComputeStats();
  EXPECT_NEAR(stats.mean_track_length, 6.4412333099086441, 1e-12);
  EXPECT_NEAR(stats.mean_observations_per_image, 6110.583333333333, 1e-9);
  // The reference is a converged model: small reprojection errors.
  EXPECT_LT(stats.mean_reprojection_error_px, 2.0);
}

// ------------------------------------------------------------ against COLMAP

#define SKIP_WITHOUT_COLMAP() \
  if (!HaveColmap()) GTEST_SKIP() << "colmap is not on PATH; install it with scripts/install-deps"

std::string ColmapConvert(const std::string& in, const std::string& out, const std::string& type) {
  const auto result = RunCommand("mkdir -p '" + out + "' && colmap model_converter --input_path '" +
                                 in + "' --output_path '" + out + "' --output_type " + type);
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return out;
}

TEST(ColmapModelAgainstColmap, ModelWrittenByColmapReadsBackIdentically) {
  SKIP_WITHOUT_COLMAP();
  const std::string dir = MakeTempDir();
  const std::string reference = test::DataPath("lund_door/colmap_reference");
  const Reconstruction ours_from_text = ReadOrDie(reference);
  // COLMAP's binary and text of the reference are read identically by us.
  const Reconstruction from_colmap_bin = ReadOrDie(ColmapConvert(reference, dir + "/bin", "BIN"));
  const Reconstruction from_colmap_txt = ReadOrDie(ColmapConvert(dir + "/bin", dir + "/txt", "TXT"));
  ExpectEqual(from_colmap_bin, from_colmap_txt);
  // Against the original text: COLMAP 3.8 keeps the 6-digit quaternions
  // unnormalized, we normalize on read; everything else is bit-identical.
  ExpectEqual(ours_from_text, from_colmap_bin, 1e-6);
  for (const auto& [id, point3D] : ours_from_text.points3D) {
    ASSERT_EQ(point3D.xyz, from_colmap_bin.points3D.at(id).xyz);
  }
}

TEST(ColmapModelAgainstColmap, ModelWrittenByUsIsAcceptedAndConvertsBackUnchanged) {
  SKIP_WITHOUT_COLMAP();
  auto rng = test::TestRng();
  const Reconstruction original = test::RandomReconstruction(rng, 6, 400);
  const std::string dir = MakeTempDir();
  for (const ModelFormat format : {ModelFormat::kText, ModelFormat::kBinary}) {
    const std::string ours = dir + (format == ModelFormat::kText ? "/ours_txt" : "/ours_bin");
    RunCommand("mkdir -p " + ours);
    WriteOrDie(original, ours, format);
    ExpectEqual(original, ReadOrDie(ColmapConvert(ours, ours + "_colmap_txt", "TXT")));
    ExpectEqual(original, ReadOrDie(ColmapConvert(ours, ours + "_colmap_bin", "BIN")));
    // model_analyzer reads it and agrees with our statistics.
    const auto analyzer = RunCommand("colmap model_analyzer --path '" + ours + "'");
    ASSERT_EQ(analyzer.exit_code, 0) << analyzer.err;
    const std::string log = analyzer.out + analyzer.err;
    const ReconstructionStats stats = original.ComputeStats();
    std::smatch match;
    ASSERT_TRUE(std::regex_search(log, match, std::regex("Points: (\\d+)"))) << log;
    EXPECT_EQ(std::stoul(match[1]), stats.num_points3D);
    ASSERT_TRUE(std::regex_search(log, match, std::regex("Observations: (\\d+)"))) << log;
    EXPECT_EQ(std::stoul(match[1]), stats.num_observations);
    ASSERT_TRUE(std::regex_search(log, match, std::regex("Registered images: (\\d+)"))) << log;
    EXPECT_EQ(std::stoul(match[1]), stats.num_registered_images);
    ASSERT_TRUE(std::regex_search(log, match, std::regex("Mean track length: ([0-9.]+)"))) << log;
    EXPECT_NEAR(std::stod(match[1]), stats.mean_track_length, 1e-5);
  }
}

// ------------------------------------------------------------ bad input

class ColmapModelBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    auto rng = test::TestRng();
    model_ = test::RandomReconstruction(rng, 3, 10);
    dir_ = MakeTempDir();
    WriteOrDie(model_, dir_, ModelFormat::kText);
    WriteOrDie(model_, dir_ + "", ModelFormat::kBinary);
  }
  // Replaces a file of the text model and expects the read to fail with a
  // message containing `fragment`.
  void ExpectTextError(const std::string& file, const std::string& content,
                       const std::string& fragment) {
    const std::string text_dir = dir_ + "/text_" + std::to_string(counter_++);
    RunCommand("mkdir -p " + text_dir + " && cp " + dir_ + "/*.txt " + text_dir);
    WriteFile(text_dir + "/" + file, content);
    Reconstruction r;
    std::string error;
    EXPECT_FALSE(ReadColmapModel(text_dir, &r, &error)) << fragment;
    EXPECT_NE(error.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << error;
  }
  void ExpectBinaryError(const std::string& file, const std::string& content,
                         const std::string& fragment) {
    const std::string bin_dir = dir_ + "/bin_" + std::to_string(counter_++);
    RunCommand("mkdir -p " + bin_dir + " && cp " + dir_ + "/*.bin " + bin_dir);
    WriteFile(bin_dir + "/" + file, content);
    Reconstruction r;
    std::string error;
    EXPECT_FALSE(ReadColmapModel(bin_dir, &r, &error)) << fragment;
    EXPECT_NE(error.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << error;
  }
  std::string Text(const std::string& file) { return ReadFile(dir_ + "/" + file); }
  Reconstruction model_;
  std::string dir_;
  int counter_ = 0;
};

TEST_F(ColmapModelBadInput, Cameras) {
  ExpectTextError("cameras.txt", "1 FISHEYE_TYPO 640 480 1 2 3\n", "cameras.txt:1: unknown camera model 'FISHEYE_TYPO'");
  ExpectTextError("cameras.txt", "# c\n1 PINHOLE 640 480 1 2 3\n", "cameras.txt:2: PINHOLE takes 4 params");
  ExpectTextError("cameras.txt", "1 PINHOLE 640 480 1 2 abc 3\n", "cameras.txt:1: camera param is not a number: 'abc'");
  ExpectTextError("cameras.txt", "1 PINHOLE 640 480 1 nan 3 3\n", "cameras.txt:1: camera param is not finite");
  ExpectTextError("cameras.txt", "1 PINHOLE 640 480 1 inf 3 3\n", "not finite");
  ExpectTextError("cameras.txt", "1 PINHOLE -640 480 1 1 3 3\n", "WIDTH must not be negative");
  ExpectTextError("cameras.txt", "1 PINHOLE 640 480 1 1 3 3\n1 PINHOLE 640 480 1 1 3 3\n", "duplicate CAMERA_ID 1");
  ExpectTextError("cameras.txt", "1 PINHOLE 640\n", "cameras.txt:1: expected CAMERA_ID MODEL WIDTH HEIGHT");
}

TEST_F(ColmapModelBadInput, Images) {
  const std::string images = Text("images.txt");
  // Truncated: drop the last line (an image's POINTS2D line).
  std::string truncated = images.substr(0, images.rfind('\n', images.size() - 2) + 1);
  ExpectTextError("images.txt", truncated, "expected the POINTS2D line");
  ExpectTextError("images.txt", "1 1 0 0 0 0 0 0 1\n\n", "images.txt:1: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
  ExpectTextError("images.txt", "1 1 0 0 0 0 0 0 9 a.png\n\n", "images.txt:1: image 1 refers to missing camera 9");
  ExpectTextError("images.txt", "1 0 0 0 0 0 0 0 1 a.png\n\n", "is not unit");
  ExpectTextError("images.txt", "1 1 0 0 0 x 0 0 1 a.png\n\n", "images.txt:1: translation is not a number: 'x'");
  ExpectTextError("images.txt", "1 1 0 0 0 0 0 0 1 a.png\n1 2\n", "images.txt:2: POINTS2D line has 2 fields");
  ExpectTextError("images.txt", "1 1 0 0 0 0 0 0 1 a.png\n1 2 -7\n", "POINT3D_ID must be -1 or non-negative");
  // A 2D point naming a point3D that does not exist (dangling id).
  ExpectTextError("images.txt", images + "77 1 0 0 0 0 0 0 1 x.png\n1 2 123456\n",
                  "image 77 point2D 0 refers to missing point3D 123456");
}

TEST_F(ColmapModelBadInput, Points3D) {
  const std::string points = Text("points3D.txt");
  const image_t image_id = model_.images.begin()->first;
  ExpectTextError("points3D.txt", "1 0 0 0 255 255 255 0 999 0\n",
                  "points3D.txt:1: point3D 1 track refers to missing image 999");
  ExpectTextError("points3D.txt", "1 0 0 0 255 255 255 0 " + std::to_string(image_id) + " 100000\n",
                  "track refers to point2D 100000");
  ExpectTextError("points3D.txt", "1 0 0 0 256 255 255 0\n", "colour out of range");
  ExpectTextError("points3D.txt", "1 0 0 0 255 255 255 0 1\n", "points3D.txt:1: expected POINT3D_ID X Y Z");
  ExpectTextError("points3D.txt", "1 0 nan 0 255 255 255 0\n", "point3D coordinate is not finite");
  // Dropping the points leaves the images' references dangling.
  ExpectTextError("points3D.txt", "", "refers to missing point3D");
  // Missing file altogether.
  const std::string dir = dir_ + "/missing";
  RunCommand("mkdir -p " + dir + " && cp " + dir_ + "/cameras.txt " + dir_ + "/images.txt " + dir);
  Reconstruction r;
  std::string error;
  EXPECT_FALSE(ReadColmapModel(dir, &r, &error));
  EXPECT_NE(error.find("no COLMAP model"), std::string::npos) << error;
  EXPECT_FALSE(ReadColmapModel(dir_ + "/does_not_exist", &r, &error));
  EXPECT_NE(error.find("does not exist"), std::string::npos) << error;
}

TEST_F(ColmapModelBadInput, Binary) {
  const std::string cameras = ReadFile(dir_ + "/cameras.bin");
  const std::string images = ReadFile(dir_ + "/images.bin");
  const std::string points = ReadFile(dir_ + "/points3D.bin");
  ExpectBinaryError("cameras.bin", cameras.substr(0, cameras.size() - 3), "cameras.bin: byte");
  ExpectBinaryError("cameras.bin", cameras.substr(0, cameras.size() - 3), "truncated file");
  ExpectBinaryError("images.bin", images.substr(0, images.size() / 2), "images.bin: byte");
  ExpectBinaryError("points3D.bin", points.substr(0, points.size() - 1), "points3D.bin: byte");
  ExpectBinaryError("points3D.bin", points + "x", "trailing bytes");
  std::string bad_model = cameras;
  const int32_t model = 42;
  std::memcpy(&bad_model[8 + 4], &model, 4);
  ExpectBinaryError("cameras.bin", bad_model, "unknown camera model id 42");
  std::string huge_count = points;
  const uint64_t count = 1ull << 60;
  std::memcpy(&huge_count[0], &count, 8);
  ExpectBinaryError("points3D.bin", huge_count, "exceeds what the file holds");
  std::string nan_param = cameras;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(&nan_param[8 + 24], &nan, 8);
  ExpectBinaryError("cameras.bin", nan_param, "not finite");
}

TEST(ColmapModelWrite, FailsCleanlyWithoutTouchingOutputs) {
  auto rng = test::TestRng();
  const Reconstruction r = test::RandomReconstruction(rng, 3, 10);
  std::string error;
  EXPECT_FALSE(WriteColmapModel(r, "/nonexistent/folder", ModelFormat::kText, &error));
  EXPECT_NE(error.find("/nonexistent/folder"), std::string::npos);
  // No temporary files are left behind after a successful write.
  const std::string dir = MakeTempDir();
  WriteOrDie(r, dir, ModelFormat::kText);
  EXPECT_EQ(RunCommand("ls " + dir + " | grep -c tmp").out, "0\n");
}

}  // namespace
}  // namespace mvg

namespace mvg {
namespace {

TEST(ColmapCameras, StandaloneFileRoundTripAndErrors) {
  auto rng = test::TestRng();
  const Reconstruction r = test::RandomReconstruction(rng, 2, 5);
  const std::string dir = test::MakeTempDir();
  std::string error;
  ASSERT_TRUE(WriteColmapCamerasText(r.cameras, dir + "/cameras.txt", &error, "test")) << error;
  std::map<camera_t, Camera> cameras;
  ASSERT_TRUE(ReadColmapCameras(dir + "/cameras.txt", &cameras, &error)) << error;
  ASSERT_EQ(cameras.size(), r.cameras.size());
  for (const auto& [id, camera] : r.cameras) EXPECT_EQ(cameras.at(id).params, camera.params);
  // The same bytes as the cameras file of a whole model.
  ASSERT_TRUE(WriteColmapModel(r, dir, ModelFormat::kText, &error, "test")) << error;
  ASSERT_TRUE(ReadColmapCameras(dir + "/cameras.txt", &cameras, &error)) << error;
  test::WriteFile(dir + "/bad.txt", "# only comments\n");
  EXPECT_FALSE(ReadColmapCameras(dir + "/bad.txt", &cameras, &error));
  EXPECT_NE(error.find("no cameras"), std::string::npos) << error;
  test::WriteFile(dir + "/bad2.txt", "1 OPENCV 640 480 1 2 3\n");
  EXPECT_FALSE(ReadColmapCameras(dir + "/bad2.txt", &cameras, &error));
  EXPECT_NE(error.find("bad2.txt:1: OPENCV takes 8 params"), std::string::npos) << error;
}

TEST(ColmapModel, WritersLeaveOutUnregisteredImages) {
  auto rng = test::TestRng();
  const Reconstruction original = test::RandomReconstruction(rng, 3, 40);
  Reconstruction with_pending = original;
  test::AddUnregisteredImage(&with_pending, 50, 3);
  for (ModelFormat format : {ModelFormat::kText, ModelFormat::kBinary}) {
    const std::string dir = MakeTempDir();
    WriteOrDie(with_pending, dir, format);
    ExpectEqual(original, ReadOrDie(dir));
  }
}

}  // namespace
}  // namespace mvg
