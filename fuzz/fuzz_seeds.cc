// fuzz-seeds GT_MODEL OUT: seed files for the fuzz targets derived from a
// rendered ground truth (mvg-render's gt/): keypoints and matches (text and
// binary) from its tracks, two-view geometries with the true relative poses,
// 2D-3D correspondences, poses and a COLMAP database. scripts/fuzz runs it;
// the files are small (a few images, a few hundred points).
#include <cstdio>
#include <string>

#include "lib/io/colmap_database.h"
#include "lib/io/colmap_model.h"
#include "lib/io/features.h"
#include "bench/true_matches.h"

namespace mvg {
namespace {

int Fail(const std::string& what) {
  std::fprintf(stderr, "error: %s\n", what.c_str());
  return 1;
}

int Main(int argc, char** argv) {
  if (argc != 3) return Fail("usage: fuzz-seeds GT_MODEL OUT");
  Reconstruction model;
  std::string error;
  if (!ReadColmapModel(argv[1], &model, &error)) return Fail(error);
  const std::string out = argv[2];

  FeatureMatches features;
  std::vector<ImageCorrespondences> correspondences;
  std::vector<ImagePose> poses;
  for (const auto& [image_id, image] : model.images) {
    ImageKeypoints& keypoints = features.images[image_id];
    keypoints.image_id = image_id;
    keypoints.camera_id = image.camera_id;
    keypoints.name = image.name;
    ImageCorrespondences& corr = correspondences.emplace_back();
    corr.image_id = image_id;
    corr.camera_id = image.camera_id;
    corr.name = image.name;
    for (const Point2D& point2D : image.points2D) {
      keypoints.keypoints.push_back({point2D.xy, 2.0, 0.5});
      if (point2D.HasPoint3D() && corr.correspondences.size() < 40) {
        corr.correspondences.push_back({point2D.xy, model.points3D.at(point2D.point3D_id).xyz,
                                        static_cast<int64_t>(point2D.point3D_id)});
      }
    }
    keypoints.has_shape = true;
    ImagePose& pose = poses.emplace_back();
    pose.image_id = image_id;
    pose.camera_id = image.camera_id;
    pose.name = image.name;
    pose.success = true;
    pose.num_correspondences = static_cast<uint32_t>(corr.correspondences.size());
    pose.cam_from_world = image.cam_from_world;
    pose.camera = model.cameras.at(image.camera_id);
    for (uint32_t k = 0; k < pose.num_correspondences; k += 2) pose.inliers.push_back(k);
  }
  // Matches: observations of one point3D in two images, at most 60 a pair.
  std::vector<TwoViewGeometry> geometries;
  AddTrueMatches(model, 60, &features, &geometries);
  const std::string problem = features.Validate();
  if (!problem.empty()) return Fail(problem);
  ColmapDatabase database;
  database.cameras = model.cameras;
  database.features = features;
  database.geometries = geometries;
  const bool ok = WriteFeatureMatches(features, out + "/matches.txt", &error) &&
                  WriteFeatureMatches(features, out + "/matches.bin", &error) &&
                  WriteTwoViewGeometries(geometries, out + "/geometries.txt", &error) &&
                  WriteTwoViewGeometries(geometries, out + "/geometries.bin", &error) &&
                  WriteCorrespondences(correspondences, out + "/correspondences.txt", &error) &&
                  WriteCorrespondences(correspondences, out + "/correspondences.bin", &error) &&
                  WritePoses(poses, out + "/poses.txt", &error) &&
                  WriteColmapDatabase(database, out + "/database.db", &error);
  if (!ok) return Fail(error);
  return 0;
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
