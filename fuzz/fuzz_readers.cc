// The single-file readers, one per target: MVG_FUZZ_READER names it.
#include "fuzz/fuzz_util.h"
#include "lib/io/bal.h"
#include "lib/io/colmap_database.h"
#include "lib/io/colmap_model.h"
#include "lib/io/depth_map.h"
#include "lib/io/features.h"
#include "lib/io/ply.h"

namespace {

using mvg::fuzz::AsString;
using mvg::fuzz::WriteScratch;

bool Read(const uint8_t* data, size_t size) {
  std::string error;
  const std::string input = AsString(data, size);
#if MVG_FUZZ_READER == 1
  mvg::Reconstruction model;
  return mvg::ReadBal(WriteScratch("problem.txt", input), &model, &error);
#elif MVG_FUZZ_READER == 2
  mvg::FeatureMatches matches;
  return mvg::ReadFeatureMatches(WriteScratch("matches", input), &matches, &error);
#elif MVG_FUZZ_READER == 3
  std::vector<mvg::TwoViewGeometry> geometries;
  return mvg::ReadTwoViewGeometries(WriteScratch("geometries", input), &geometries, &error);
#elif MVG_FUZZ_READER == 4
  std::vector<mvg::ImageCorrespondences> images;
  return mvg::ReadCorrespondences(WriteScratch("correspondences", input), &images, &error);
#elif MVG_FUZZ_READER == 5
  std::vector<mvg::ImagePose> poses;
  return mvg::ReadPoses(WriteScratch("poses.txt", input), &poses, &error);
#elif MVG_FUZZ_READER == 6
  // cameras.txt, or cameras.bin when the input starts with a byte below 32
  // (binary files start with a little-endian count).
  std::map<mvg::camera_t, mvg::Camera> cameras;
  const bool binary = size > 0 && data[0] < 32;
  return mvg::ReadColmapCameras(WriteScratch(binary ? "cameras.bin" : "cameras.txt", input), &cameras, &error);
#elif MVG_FUZZ_READER == 7
  mvg::DepthMap depth;
  return mvg::ReadDepthMap(WriteScratch("view.depth", input), &depth, &error);
#elif MVG_FUZZ_READER == 8
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<uint8_t, 3>> colors;
  return mvg::ReadPlyPoints(WriteScratch("points.ply", input), &points, &colors, &error);
#elif MVG_FUZZ_READER == 9
  mvg::ColmapDatabase database;
  return mvg::ReadColmapDatabase(WriteScratch("database.db", input), &database, &error);
#else
#error "MVG_FUZZ_READER must name a reader"
#endif
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Read(data, size);
  return 0;
}
