// How accurate are keypoints? Measured against another extractor's keypoints
// of the same images (COLMAP's) and against a reference reconstruction (its
// poses and cameras), so a pixel-convention or scale-dependent bias shows as
// a number (bench/sift_accuracy, docs/match.md "Keypoint accuracy").
#pragma once

#include <map>
#include <string>
#include <vector>

#include "lib/scene/features.h"
#include "lib/scene/reconstruction.h"
#include "lib/scene/two_view_geometry.h"

namespace mvg {

// One keypoint of set a paired with one of set b: offset = b.xy - a.xy (px).
struct KeypointOffset {
  double dx = 0, dy = 0;
  double scale = 0;  // a's scale (Gaussian sigma, px).
  double x = 0, y = 0;  // a's position.
};

// Pairs each keypoint of `a` with the nearest keypoint of `b` within
// max_distance_px whose scale is within a factor max_scale_ratio of its own
// (both sets need has_shape), keeping mutual nearest pairs only (so a
// location with two orientations pairs once). Empty for empty sets.
std::vector<KeypointOffset> PairKeypoints(const ImageKeypoints& a, const ImageKeypoints& b, double max_distance_px,
                                          double max_scale_ratio);

struct OffsetSummary {
  size_t count = 0;
  double mean_dx = 0, mean_dy = 0;
  double median_dx = 0, median_dy = 0;
  // Standard deviation of dx and dy about their means (px).
  double std_dx = 0, std_dy = 0;
};
OffsetSummary SummarizeOffsets(const std::vector<KeypointOffset>& offsets);

// The SIFT octave of a keypoint of Gaussian scale sigma with sigma_0 = 1.6
// (COLMAP's and OpenCV's): floor(log2(sigma / 1.6)), -1 for the upsampled
// first octave.
int ScaleOctave(double scale);

// Reprojection errors of one keypoint set against a reference model: every
// track of the reference (point3D with >= 2 observations) is re-observed by
// the keypoint of `keypoints_by_name[image name]` nearest to each of its
// observations (within max_distance_px), triangulated again (DLT on the
// reference's poses and undistorted cameras) from those keypoints, and
// reprojected into them. Observations without a keypoint that near are left
// out, tracks with fewer than two left are skipped.
struct ReprojectionSummary {
  size_t tracks = 0;
  size_t observations = 0;
  double mean_px = 0, median_px = 0, rms_px = 0;
};
ReprojectionSummary ReprojectReferenceTracks(const Reconstruction& reference,
                                             const std::map<std::string, const ImageKeypoints*>& keypoints_by_name,
                                             double max_distance_px);

// Sampson distances (px: the normalized-plane distance times the mean focal
// length of the two cameras) of the inlier matches of `geometries` under
// the relative pose of the reference model (E = [t]x R of cam2_from_cam1,
// on undistorted normalized coordinates). Images are found by name; pairs
// with an image the reference lacks are skipped.
std::vector<double> ReferenceSampsonErrorsPx(const Reconstruction& reference, const FeatureMatches& features,
                                             const std::vector<TwoViewGeometry>& geometries);

double Median(std::vector<double> values);

}  // namespace mvg
