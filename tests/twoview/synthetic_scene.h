// A synthetic multi-view scene with ground truth for the end-to-end tests
// and the demo (scripts/demo-twoview.sh): ground-truth tracks turned into
// keypoints (Gaussian pixel noise) and matches (a given fraction of outlier
// matches added), plus the evaluation of tool outputs against the truth.
#pragma once

#include <map>
#include <random>
#include <string>
#include <vector>

#include "lib/io/features.h"
#include "lib/scene/reconstruction.h"

namespace mvg::synthetic {

struct SceneOptions {
  uint64_t seed = 0;
  int num_images = 10;
  int num_points = 2000;
  double noise_px = 0.5;
  double outlier_ratio = 0.3;  // Of the matches of each pair.
  int min_common_points = 80;  // Pairs sharing fewer are not matched.
};

struct Scene {
  Reconstruction truth;  // Cameras, true poses, noisy keypoints as points2D, true points3D with tracks.
  FeatureMatches features;  // Keypoints (same ids and order as truth.images' points2D) and matches.
  std::vector<ImageCorrespondences> correspondences;  // Per image, with outliers.
  double extent = 0;  // Diagonal of the points' bounding box.
};

Scene MakeScene(const SceneOptions& options);
// The same from the truth of a rendered scene (mvg-render's gt/ model: true
// cameras, poses, points3D and their exact projections): its tracks become
// noisy keypoints, matches and correspondences as above (num_images and
// num_points are the model's).
Scene SceneFromTruth(const Reconstruction& rendered, const SceneOptions& options);

// Writes DIR/{cameras.txt, matches.txt, matches.bin, correspondences.txt}
// and the models DIR/truth (everything) and DIR/poses_only (true poses, no
// points). False with an error on I/O failure.
bool WriteScene(const Scene& scene, const std::string& dir, std::string* error);

struct ErrorStats {
  size_t count = 0;
  double median = 0, p95 = 0, max = 0;
};
ErrorStats Summarize(std::vector<double> values);

// Relative rotation error (degrees) of every geometry with a pose
// (CALIBRATED, UNCALIBRATED, PLANAR, PANORAMIC) against the truth;
// `num_without_pose` counts the other pairs.
ErrorStats EvaluateGeometries(const Reconstruction& truth, const std::vector<TwoViewGeometry>& geometries,
                              size_t* num_without_pose);
// Rotation error (degrees) of each pose against the truth image of the same
// name; unsuccessful poses counted in num_failed.
ErrorStats EvaluatePoses(const Reconstruction& truth, const std::vector<ImagePose>& poses, size_t* num_failed);
ErrorStats EvaluateModelPoses(const Reconstruction& truth, const Reconstruction& model);
// Distance of each point3D of `model` to the true point most of its track
// observes (by image name and point2D index), as a fraction of the extent.
// num_wrong counts points whose track mixes several true points. Only points
// with at least min_track_length observations count.
ErrorStats EvaluatePoints(const Reconstruction& truth, double extent, const Reconstruction& model, size_t* num_wrong,
                          size_t min_track_length = 0);

// Removes one image (and its observations; points left with fewer than two
// observations go too).
void RemoveImage(Reconstruction* reconstruction, const std::string& name);

}  // namespace mvg::synthetic
