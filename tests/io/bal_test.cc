#include "lib/io/bal.h"

#include <gtest/gtest.h>

#include <fstream>

#include "lib/geometry/rotation.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

Reconstruction ReadBalOrDie(const std::string& path) {
  Reconstruction r;
  std::string error;
  EXPECT_TRUE(ReadBal(path, &r, &error)) << error;
  return r;
}

TEST(Bal, ReadsRealProblems) {
  const Reconstruction dubrovnik = ReadBalOrDie(test::DataPath("bal/dubrovnik-3-7-pre.txt"));
  EXPECT_EQ(dubrovnik.images.size(), 3u);
  EXPECT_EQ(dubrovnik.points3D.size(), 7u);
  EXPECT_EQ(dubrovnik.NumObservations(), 19u);
  EXPECT_EQ(dubrovnik.Validate(), "");
  const Reconstruction ladybug = ReadBalOrDie(test::DataPath("bal/ladybug-49-1800-pre.txt"));
  EXPECT_EQ(ladybug.images.size(), 49u);
  EXPECT_EQ(ladybug.points3D.size(), 1800u);
  EXPECT_EQ(ladybug.NumObservations(), 10863u);
  EXPECT_EQ(ladybug.Validate(), "");
  // A real problem before optimization: the projections are close to the
  // observations, which only holds if the sign conventions are right.
  const ReconstructionStats stats = ladybug.ComputeStats();
  EXPECT_LT(stats.median_reprojection_error_px, 5.0);
}

// The converted COLMAP camera reproduces BAL's own projection formula,
// evaluated here directly from the file's numbers.
TEST(Bal, ConvertedModelReproducesBalProjection) {
  const std::string path = test::DataPath("bal/ladybug-49-1800-pre.txt");
  std::ifstream file(path);
  size_t nc, np, no;
  file >> nc >> np >> no;
  std::vector<std::tuple<size_t, size_t, double, double>> obs(no);
  for (auto& [c, p, u, v] : obs) file >> c >> p >> u >> v;
  std::vector<double> cams(9 * nc), pts(3 * np);
  for (double& x : cams) file >> x;
  for (double& x : pts) file >> x;
  const Reconstruction r = ReadBalOrDie(path);
  // The problem is before optimization: 31 of its observations are of points
  // behind their camera (BAL's P.z >= 0), and must be behind ours too.
  int behind = 0;
  for (size_t i = 0; i < no; ++i) {
    const auto& [c, p, u, v] = obs[i];
    const double* cam = &cams[9 * c];
    const Eigen::Vector3d X(pts[3 * p], pts[3 * p + 1], pts[3 * p + 2]);
    const Eigen::Vector3d P = RotationFromAngleAxis(Eigen::Vector3d(cam[0], cam[1], cam[2])) * X +
                              Eigen::Vector3d(cam[3], cam[4], cam[5]);
    const Eigen::Vector2d pn = -P.head<2>() / P.z();
    const double rr = 1 + cam[7] * pn.squaredNorm() + cam[8] * pn.squaredNorm() * pn.squaredNorm();
    const Eigen::Vector2d bal_uv = cam[6] * rr * pn;
    // Ours: COLMAP frame, RADIAL camera, pixel = (u + cx, cy - v).
    const Image& image = r.images.at(c + 1);
    const Camera& camera = r.cameras.at(image.camera_id);
    const auto xy = camera.ImgFromCam(image.cam_from_world * r.points3D.at(p + 1).xyz);
    EXPECT_EQ(bool(xy), P.z() < 0);
    if (!xy) {
      ++behind;
      continue;
    }
    EXPECT_NEAR(xy->x() - camera.PrincipalPointX(), bal_uv.x(), 1e-6);
    EXPECT_NEAR(camera.PrincipalPointY() - xy->y(), bal_uv.y(), 1e-6);
  }
  EXPECT_EQ(behind, 31);
}

TEST(Bal, RoundTrip) {
  const Reconstruction original = ReadBalOrDie(test::DataPath("bal/ladybug-49-1800-pre.txt"));
  const std::string dir = test::MakeTempDir();
  std::string error;
  ASSERT_TRUE(WriteBal(original, dir + "/out.txt", &error)) << error;
  const Reconstruction again = ReadBalOrDie(dir + "/out.txt");
  std::vector<std::string> differences;
  EXPECT_TRUE(ReconstructionsEqual(original, again, 1e-12, &differences))
      << (differences.empty() ? "" : differences.front());
  // Writing the same model twice gives the same bytes (determinism). A second
  // round trip is equal only to 1e-12: angle-axis -> quaternion -> angle-axis
  // and u + cx - cx each move the last bits.
  ASSERT_TRUE(WriteBal(original, dir + "/out2.txt", &error)) << error;
  EXPECT_TRUE(test::ReadFile(dir + "/out.txt") == test::ReadFile(dir + "/out2.txt"));
}

TEST(Bal, RejectsCamerasItCannotRepresent) {
  auto rng = test::TestRng();
  Reconstruction r = test::RandomReconstruction(rng, 3, 10);
  r.cameras[2] = Camera::CreateDefault(2, CameraModelId::kOpenCV, 500, 640, 480);
  std::string error;
  EXPECT_FALSE(WriteBal(r, test::MakeTempDir() + "/x.txt", &error));
  EXPECT_NE(error.find("BAL cannot represent camera"), std::string::npos) << error;
}

TEST(Bal, BadInput) {
  const std::string dir = test::MakeTempDir();
  const std::string good = test::ReadFile(test::DataPath("bal/dubrovnik-3-7-pre.txt"));
  int counter = 0;
  auto expect_error = [&](const std::string& content, const std::string& fragment) {
    const std::string path = dir + "/bad" + std::to_string(counter++) + ".txt";
    test::WriteFile(path, content);
    Reconstruction r;
    std::string error;
    EXPECT_FALSE(ReadBal(path, &r, &error)) << fragment;
    EXPECT_NE(error.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << error;
  };
  expect_error("", "bad0.txt:1: unexpected end of file, expected header");
  expect_error("3 7\n", "header must be");
  expect_error(good.substr(0, good.size() / 2), "unexpected end of file");
  expect_error("1 1 1\n0 5 1 2\n", "point_index 5 out of range");
  expect_error("1 1 1\n3 0 1 2\n", "camera_index 3 out of range");
  expect_error("1 1 1\n0 0 1 x\n", "bad5.txt:2: y is not a number: 'x'");
  expect_error("1 1 1\n0 0 1 2\n0\n0\n0\n0\n0\n0\n500\n0\n0\n1\nnan\n1\n", "bad6.txt:13: parameter is not finite");
  expect_error(good + "1.0\n", "trailing data");
  expect_error("1 1 1\n0 0 1 2\n0\n0\n0\n0\n0\n0\n-5\n0\n0\n1\n1\n1\n", "non-positive focal length");
  // Header counts beyond what the file can hold fail before allocating
  // (#16: 2^32 points was std::bad_alloc).
  expect_error("1 4294967296 1\n0 0 1 2\n", "num_points 4294967296 exceeds what the file holds");
  expect_error("1 1 1000000000000\n0 0 1 2\n", "num_observations 1000000000000 exceeds");
  // Found by fuzz_bal: a coordinate whose derived image width overflows.
  expect_error("1 1 1\n0 0 5.5e71 2\n0\n0\n0\n0\n0\n0\n500\n0\n0\n1\n1\n1\n", "beyond +-10^8 pixels");
  expect_error("1000000 1 1\n0 0 1 2\n", "num_cameras 1000000 exceeds");
  Reconstruction r;
  std::string error;
  EXPECT_FALSE(ReadBal(dir + "/missing.txt", &r, &error));
  EXPECT_NE(error.find("cannot open"), std::string::npos);
}

}  // namespace
}  // namespace mvg
