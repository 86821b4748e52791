#include "lib/io/ply.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace mvg {
namespace {

TEST(Ply, RoundTripPointsAndColours) {
  auto rng = test::TestRng();
  const Reconstruction r = test::RandomReconstruction(rng, 4, 100);
  const std::string path = test::MakeTempDir() + "/cloud.ply";
  std::string error;
  PlyOptions options;
  options.with_cameras = true;
  options.comment = "test";
  ASSERT_TRUE(WritePly(r, path, &error, options)) << error;
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<uint8_t, 3>> colors;
  ASSERT_TRUE(ReadPlyPoints(path, &points, &colors, &error)) << error;
  ASSERT_EQ(points.size(), r.points3D.size() + r.images.size());
  size_t i = 0;
  for (const auto& [id, point3D] : r.points3D) {
    EXPECT_EQ(points[i], point3D.xyz);
    EXPECT_EQ(colors[i], point3D.color);
    ++i;
  }
  for (const auto& [id, image] : r.images) {
    EXPECT_LT((points[i] - image.CenterInWorld()).norm(), 1e-12);
    EXPECT_EQ(colors[i], (std::array<uint8_t, 3>{255, 0, 0}));
    ++i;
  }
}

TEST(Ply, BadInput) {
  const std::string dir = test::MakeTempDir();
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<uint8_t, 3>> colors;
  std::string error;
  test::WriteFile(dir + "/a.ply", "not a ply\n");
  EXPECT_FALSE(ReadPlyPoints(dir + "/a.ply", &points, &colors, &error));
  EXPECT_NE(error.find("a.ply:1: not a PLY file"), std::string::npos) << error;
  test::WriteFile(dir + "/b.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\n"
                                  "property double y\nproperty double z\nend_header\n1 2 3\n4 5\n");
  EXPECT_FALSE(ReadPlyPoints(dir + "/b.ply", &points, &colors, &error));
  EXPECT_NE(error.find("b.ply:9: vertex has 2 fields, expected 3"), std::string::npos) << error;
  test::WriteFile(dir + "/c.ply", "ply\nformat binary_little_endian 1.0\nend_header\n");
  EXPECT_FALSE(ReadPlyPoints(dir + "/c.ply", &points, &colors, &error));
  EXPECT_NE(error.find("only ASCII"), std::string::npos) << error;
}

}  // namespace
}  // namespace mvg
