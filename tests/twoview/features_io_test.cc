#include "lib/io/features.h"

#include <gtest/gtest.h>

#include "lib/util/text.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

using test::Uniform;

FeatureMatches RandomFeatures(std::mt19937_64& rng, bool shape, uint32_t dim) {
  FeatureMatches features;
  for (image_t id : {1u, 2u, 5u}) {
    ImageKeypoints& image = features.images[id];
    image.image_id = id;
    image.camera_id = id % 2 + 1;
    image.name = "img_" + std::to_string(id) + ".png";
    image.has_shape = shape;
    image.descriptor_dim = dim;
    for (int k = 0; k < 20; ++k) {
      Keypoint kp;
      kp.xy = test::UniformVector2(rng, {0, 0}, {1000, 700});
      if (shape) {
        kp.scale = Uniform(rng, 1, 5);
        kp.orientation = Uniform(rng, -3, 3);
      }
      image.keypoints.push_back(kp);
      for (uint32_t d = 0; d < dim; ++d) image.descriptors.push_back(static_cast<uint8_t>(rng() % 256));
    }
  }
  for (auto [a, b] : {std::pair<image_t, image_t>{1, 2}, {1, 5}, {5, 2}}) {
    ImagePairMatches pair{a, b, {}};
    for (int k = 0; k < 7; ++k) pair.matches.push_back({uint32_t(rng() % 20), uint32_t(rng() % 20)});
    features.pairs.push_back(pair);
  }
  return features;
}

void ExpectEqual(const FeatureMatches& a, const FeatureMatches& b) {
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, image] : a.images) {
    const ImageKeypoints& other = b.images.at(id);
    EXPECT_EQ(image.name, other.name);
    EXPECT_EQ(image.camera_id, other.camera_id);
    EXPECT_EQ(image.has_shape, other.has_shape);
    EXPECT_EQ(image.descriptors, other.descriptors);
    ASSERT_EQ(image.keypoints.size(), other.keypoints.size());
    for (size_t k = 0; k < image.keypoints.size(); ++k) {
      EXPECT_EQ(image.keypoints[k].xy, other.keypoints[k].xy);  // Bit-exact.
      EXPECT_EQ(image.keypoints[k].scale, other.keypoints[k].scale);
      EXPECT_EQ(image.keypoints[k].orientation, other.keypoints[k].orientation);
    }
  }
  ASSERT_EQ(a.pairs.size(), b.pairs.size());
  for (size_t p = 0; p < a.pairs.size(); ++p) {
    EXPECT_EQ(a.pairs[p].image_id1, b.pairs[p].image_id1);
    EXPECT_EQ(a.pairs[p].image_id2, b.pairs[p].image_id2);
    EXPECT_EQ(a.pairs[p].matches, b.pairs[p].matches);
  }
}

TEST(FeatureMatchesIo, RoundTripTextAndBinary) {
  auto rng = test::TestRng();
  const std::string dir = test::MakeTempDir();
  for (bool shape : {false, true}) {
    for (uint32_t dim : {0u, 8u}) {
      const FeatureMatches features = RandomFeatures(rng, shape, dim);
      for (const std::string name : {"m.txt", "m.bin"}) {
        std::string error;
        ASSERT_TRUE(WriteFeatureMatches(features, dir + "/" + name, &error, "test writer")) << error;
        FeatureMatches read;
        ASSERT_TRUE(ReadFeatureMatches(dir + "/" + name, &read, &error)) << error;
        ExpectEqual(features, read);
      }
    }
  }
  EXPECT_EQ(test::ReadFile(dir + "/m.txt").rfind("# test writer\n", 0), 0u);
  EXPECT_EQ(test::ReadFile(dir + "/m.bin").rfind("MVGFEAT1", 0), 0u);
}

TEST(FeatureMatchesIo, BadInputNamesFileAndLine) {
  const std::string dir = test::MakeTempDir();
  const std::string path = dir + "/bad.txt";
  std::string error;
  FeatureMatches features;
  test::WriteFile(path, "# c\nIMAGE 1 1 a.png 2 0 0\n1 2\n3 oops\n");
  EXPECT_FALSE(ReadFeatureMatches(path, &features, &error));
  EXPECT_EQ(error, path + ":4: keypoint y is not a number: 'oops'");
  // Found by fuzz_matches: a line of carriage returns gave every text reader
  // an empty token list (tokens[0] read out of bounds); it is blank now.
  test::WriteFile(path, "# c\n\r\r\r\nIMAGE 1 1 a.png 1 0 0\n\r\r\n1 2\n");
  EXPECT_TRUE(ReadFeatureMatches(path, &features, &error)) << error;
  EXPECT_EQ(features.images.at(1).keypoints.size(), 1u);
  test::WriteFile(path, "IMAGE 1 1 a.png 1 0 0\n1 2\nIMAGE 2 1 b.png 1 0 0\n1 2\nPAIR 1 2 1\n0 1\n");
  EXPECT_FALSE(ReadFeatureMatches(path, &features, &error));
  EXPECT_NE(error.find("match (0, 1) out of range"), std::string::npos) << error;
  test::WriteFile(path, "IMAGE 1 1 a.png 1 0 0\n1 2\nPAIR 1 3 0\n");
  EXPECT_FALSE(ReadFeatureMatches(path, &features, &error));
  EXPECT_NE(error.find("unknown image"), std::string::npos) << error;
  test::WriteFile(path, "IMAGE 1 1 a.png 2 0 0\n1 2\n");
  EXPECT_FALSE(ReadFeatureMatches(path, &features, &error));
  EXPECT_NE(error.find("unexpected end of file"), std::string::npos) << error;
  // Truncated binary.
  auto rng = test::TestRng();
  ASSERT_TRUE(WriteFeatureMatches(RandomFeatures(rng, true, 4), dir + "/m.bin", &error));
  std::string bytes = test::ReadFile(dir + "/m.bin");
  test::WriteFile(dir + "/cut.bin", bytes.substr(0, bytes.size() - 3));
  EXPECT_FALSE(ReadFeatureMatches(dir + "/cut.bin", &features, &error));
  EXPECT_NE(error.find("byte"), std::string::npos) << error;
}

// A count in a binary header is checked against the bytes left before
// anything is allocated: a small file claiming 10^8 keypoints or inliers is
// refused at once (it used to allocate gigabytes before saying "truncated").
TEST(BinaryIo, HugeCountsInSmallFilesFailBeforeAllocating) {
  const std::string dir = test::MakeTempDir();
  std::string error;
  FeatureMatches features;
  ImageKeypoints& image = features.images[1];
  image.image_id = 1;
  image.camera_id = 1;
  image.name = "a.png";
  image.keypoints.resize(3);
  ASSERT_TRUE(WriteFeatureMatches(features, dir + "/m.bin", &error)) << error;
  std::string bytes = test::ReadFile(dir + "/m.bin");
  // magic 8, images 8, image id 4, camera id 4, name length 8, "a.png".
  const size_t keypoints_at = 8 + 8 + 4 + 4 + 8 + 5;
  const uint64_t claimed = 100000000;
  bytes.replace(keypoints_at, 8, reinterpret_cast<const char*>(&claimed), 8);
  test::WriteFile(dir + "/huge.bin", bytes);
  FeatureMatches read;
  EXPECT_FALSE(ReadFeatureMatches(dir + "/huge.bin", &read, &error));
  EXPECT_NE(error.find("number of keypoints 100000000 exceeds what the file holds"), std::string::npos) << error;

  std::vector<TwoViewGeometry> geometries(1);
  geometries[0].image_id1 = 1;
  geometries[0].image_id2 = 2;
  geometries[0].config = TwoViewConfig::kCalibrated;
  geometries[0].inlier_matches = {{0, 1}};
  ASSERT_TRUE(WriteTwoViewGeometries(geometries, dir + "/g.bin", &error)) << error;
  bytes = test::ReadFile(dir + "/g.bin");
  // magic 8, geometries 8, image ids 4 + 4, config 4.
  bytes.replace(28, 8, reinterpret_cast<const char*>(&claimed), 8);
  test::WriteFile(dir + "/huge_g.bin", bytes);
  std::vector<TwoViewGeometry> read_geometries;
  EXPECT_FALSE(ReadTwoViewGeometries(dir + "/huge_g.bin", &read_geometries, &error));
  EXPECT_NE(error.find("number of inliers 100000000 exceeds what the file holds"), std::string::npos) << error;
}

TEST(BinaryIo, EmptyFilesAreRefusedByEveryReader) {
  const std::string path = test::MakeTempDir() + "/empty";
  test::WriteFile(path, "");
  std::string error;
  FeatureMatches features;
  EXPECT_FALSE(ReadFeatureMatches(path, &features, &error));
  EXPECT_EQ(error, path + ": empty file (0 bytes)");
  std::vector<TwoViewGeometry> geometries;
  EXPECT_FALSE(ReadTwoViewGeometries(path, &geometries, &error));
  EXPECT_EQ(error, path + ": empty file (0 bytes)");
  std::vector<ImageCorrespondences> correspondences;
  EXPECT_FALSE(ReadCorrespondences(path, &correspondences, &error));
  EXPECT_EQ(error, path + ": empty file (0 bytes)");
  std::vector<ImagePose> poses;
  EXPECT_FALSE(ReadPoses(path, &poses, &error));
  EXPECT_EQ(error, path + ": empty file (0 bytes)");
}

TEST(TwoViewGeometriesIo, RoundTripTextAndBinary) {
  auto rng = test::TestRng();
  std::vector<TwoViewGeometry> geometries(3);
  for (size_t g = 0; g < geometries.size(); ++g) {
    geometries[g].image_id1 = g + 1;
    geometries[g].image_id2 = g + 7;
    geometries[g].config = static_cast<TwoViewConfig>(g + 2);
    geometries[g].E = Eigen::Matrix3d::Random();
    geometries[g].F = Eigen::Matrix3d::Random();
    geometries[g].H = Eigen::Matrix3d::Random();
    geometries[g].cam2_from_cam1 = test::RandomRigid3d(rng);
    geometries[g].num_in_front = 3 * g;
    for (int k = 0; k < 5 * int(g); ++k) geometries[g].inlier_matches.push_back({uint32_t(k), uint32_t(2 * k)});
  }
  const std::string dir = test::MakeTempDir();
  for (const std::string name : {"g.txt", "g.bin"}) {
    std::string error;
    ASSERT_TRUE(WriteTwoViewGeometries(geometries, dir + "/" + name, &error, "w")) << error;
    std::vector<TwoViewGeometry> read;
    ASSERT_TRUE(ReadTwoViewGeometries(dir + "/" + name, &read, &error)) << error;
    ASSERT_EQ(read.size(), geometries.size());
    for (size_t g = 0; g < read.size(); ++g) {
      EXPECT_EQ(read[g].image_id1, geometries[g].image_id1);
      EXPECT_EQ(read[g].image_id2, geometries[g].image_id2);
      EXPECT_EQ(read[g].config, geometries[g].config);
      EXPECT_EQ(read[g].E, geometries[g].E);
      EXPECT_EQ(read[g].F, geometries[g].F);
      EXPECT_EQ(read[g].H, geometries[g].H);
      // w-first on disk; the normalized quaternion reads back to 1 ulp.
      EXPECT_TRUE(read[g].cam2_from_cam1.rotation.coeffs().isApprox(geometries[g].cam2_from_cam1.rotation.coeffs(), 1e-15));
      EXPECT_EQ(read[g].cam2_from_cam1.translation, geometries[g].cam2_from_cam1.translation);
      EXPECT_EQ(read[g].inlier_matches, geometries[g].inlier_matches);
      EXPECT_EQ(read[g].num_in_front, geometries[g].num_in_front);
    }
  }
  // The text form puts w first.
  const std::string text = test::ReadFile(dir + "/g.txt");
  const Eigen::Quaterniond& q = geometries[0].cam2_from_cam1.rotation;
  EXPECT_NE(text.find("CAM2_FROM_CAM1 " + FormatDouble(q.w()) + " " + FormatDouble(q.x())), std::string::npos);
  test::WriteFile(dir + "/bad.txt", "GEOMETRY 1 2 BOGUS 0 0\n");
  std::vector<TwoViewGeometry> read;
  std::string error;
  EXPECT_FALSE(ReadTwoViewGeometries(dir + "/bad.txt", &read, &error));
  EXPECT_EQ(error, dir + "/bad.txt:1: unknown config: 'BOGUS'");
}

TEST(CorrespondencesIo, RoundTripTextAndBinary) {
  auto rng = test::TestRng();
  std::vector<ImageCorrespondences> images(2);
  for (size_t i = 0; i < images.size(); ++i) {
    images[i].image_id = 10 + i;
    images[i].camera_id = 1;
    images[i].name = "v" + std::to_string(i) + ".jpg";
    for (int k = 0; k < 9; ++k) {
      Correspondence2D3D c;
      c.xy = test::UniformVector2(rng, {0, 0}, {100, 100});
      c.xyz = Eigen::Vector3d::Random();
      c.point3D_id = k % 3 == 0 ? -1 : k;
      images[i].correspondences.push_back(c);
    }
  }
  const std::string dir = test::MakeTempDir();
  for (const std::string name : {"c.txt", "c.bin"}) {
    std::string error;
    ASSERT_TRUE(WriteCorrespondences(images, dir + "/" + name, &error)) << error;
    std::vector<ImageCorrespondences> read;
    ASSERT_TRUE(ReadCorrespondences(dir + "/" + name, &read, &error)) << error;
    ASSERT_EQ(read.size(), 2u);
    for (size_t i = 0; i < 2; ++i) {
      EXPECT_EQ(read[i].name, images[i].name);
      ASSERT_EQ(read[i].correspondences.size(), images[i].correspondences.size());
      for (size_t k = 0; k < read[i].correspondences.size(); ++k) {
        EXPECT_EQ(read[i].correspondences[k].xy, images[i].correspondences[k].xy);
        EXPECT_EQ(read[i].correspondences[k].xyz, images[i].correspondences[k].xyz);
        EXPECT_EQ(read[i].correspondences[k].point3D_id, images[i].correspondences[k].point3D_id);
      }
    }
  }
}

TEST(PosesIo, RoundTrip) {
  auto rng = test::TestRng();
  std::vector<ImagePose> poses(2);
  poses[0].image_id = 3;
  poses[0].camera_id = 1;
  poses[0].name = "a.png";
  poses[0].success = true;
  poses[0].num_correspondences = 10;
  poses[0].cam_from_world = test::RandomRigid3d(rng);
  poses[0].camera = Camera::Create(1, CameraModelId::kSimpleRadial, 640, 480, {500, 320, 240, 0.01});
  poses[0].inliers = {0, 3, 9};
  poses[1] = poses[0];
  poses[1].image_id = 4;
  poses[1].success = false;
  poses[1].cam_from_world = Rigid3d();
  poses[1].inliers.clear();
  const std::string path = test::MakeTempDir() + "/poses.txt";
  std::string error;
  ASSERT_TRUE(WritePoses(poses, path, &error, "w")) << error;
  std::vector<ImagePose> read;
  ASSERT_TRUE(ReadPoses(path, &read, &error)) << error;
  ASSERT_EQ(read.size(), 2u);
  EXPECT_TRUE(read[0].success);
  EXPECT_FALSE(read[1].success);
  EXPECT_EQ(read[0].inliers, poses[0].inliers);
  EXPECT_EQ(read[0].camera.params, poses[0].camera.params);
  EXPECT_EQ(read[0].cam_from_world.translation, poses[0].cam_from_world.translation);
  EXPECT_LT((read[0].cam_from_world.rotation.coeffs() - poses[0].cam_from_world.rotation.coeffs()).norm(), 1e-15);
  // Two POSE lines for one image were read as two poses (#16).
  poses[1].image_id = 3;
  ASSERT_TRUE(WritePoses(poses, path, &error, "w")) << error;
  EXPECT_FALSE(ReadPoses(path, &read, &error));
  EXPECT_NE(error.find("poses.txt:8: image id 3 has a second POSE line"), std::string::npos) << error;
}

// Two IMAGE blocks for one image id, in text and in binary (#16).
TEST(CorrespondencesIo, DuplicateImageIdsAreRefused) {
  std::vector<ImageCorrespondences> images(2);
  for (ImageCorrespondences& image : images) {
    image.image_id = 7;
    image.camera_id = 1;
    image.name = "v.jpg";
    image.correspondences.resize(1);
  }
  const std::string dir = test::MakeTempDir();
  for (const std::string name : {"c.txt", "c.bin"}) {
    std::string error;
    ASSERT_TRUE(WriteCorrespondences(images, dir + "/" + name, &error)) << error;
    std::vector<ImageCorrespondences> read;
    EXPECT_FALSE(ReadCorrespondences(dir + "/" + name, &read, &error)) << name;
    EXPECT_NE(error.find("image id 7"), std::string::npos) << error;
  }
}

}  // namespace
}  // namespace mvg
