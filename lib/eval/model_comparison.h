// Comparing a reconstruction with a reference (the rig's ground truth,
// COLMAP's result, any COLMAP model), images paired by name.
//
// Alignment reference_from_model: Umeyama's similarity (sim3) or rigid
// transform (se3) on the camera centres of the common images, made robust by
// LO-RANSAC (3-centre samples, inlier when the aligned centre lies within
// max_center_error_relative * extent of the reference centre, then the least
// squares fit on all inliers); or the identity (none). extent = the largest
// distance between two reference camera centres of common images.
//
// Per common image, after alignment: rotation error = the angle of
// R_ref R_aligned^T (degrees), centre error = |reference_from_model *
// c_model - c_ref| (the reference's units) and its ratio to the extent.
//
// Relative poses (alignment-free), over every pair (i, j) of reference
// images: cam_j_from_cam_i in both; the rotation error is the angle between
// the two relative rotations, the translation error the angle between the
// two translation directions; a pair's error is the larger of the two, +inf
// when either image is missing from the model. AUC at threshold t: the area
// under the recall-error curve on [0, t] divided by t (the pose AUC of
// SuperGlue's and COLMAP's / GLOMAP's benchmarks), over all reference pairs.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lib/eval/match_scoring.h"
#include "lib/geometry/rigid3d.h"
#include "lib/scene/reconstruction.h"

namespace mvg {

enum class AlignmentMode { kSim3, kSe3, kNone };
std::optional<AlignmentMode> AlignmentModeFromName(const std::string& name);
const char* AlignmentModeName(AlignmentMode mode);

struct ModelComparisonOptions {
  AlignmentMode alignment = AlignmentMode::kSim3;
  // RANSAC inlier threshold on the aligned centre distance, as a fraction of
  // the extent.
  double max_center_error_relative = 0.05;
  int max_ransac_trials = 10000;
  uint64_t seed = 0;
  std::vector<double> auc_thresholds_deg = {1, 2, 5, 10};
  // Point accuracy (with a rig truth): fractions of the true surface's extent.
  std::vector<double> point_accuracy_thresholds = {0.001, 0.01};
  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct ImageComparison {
  std::string name;
  image_t model_image_id = kInvalidImageId;
  image_t reference_image_id = kInvalidImageId;
  double rotation_error_deg = 0;
  double center_error = 0;           // Reference units.
  double center_error_relative = 0;  // center_error / extent.
  bool alignment_inlier = false;
};

struct PointAccuracy {
  size_t num_points = 0;     // Model points seen by at least one common image with truth there.
  double extent = 0;          // Bounding-box diagonal of the rig's true points3D.
  double median_error = 0;    // Distance to the true surface along the viewing rays (reference units).
  std::vector<double> thresholds;  // As options.point_accuracy_thresholds.
  std::vector<double> fraction_within;  // Fraction of num_points within threshold * extent.
};

struct ModelComparison {
  AlignmentMode alignment = AlignmentMode::kSim3;
  Sim3d reference_from_model;
  size_t num_model_images = 0;
  size_t num_reference_images = 0;
  size_t num_common_images = 0;
  size_t num_alignment_inliers = 0;
  double extent = 0;
  // The common reference centres lie nearly on a line (second principal
  // spread below 10% of the first, e.g. a straight walk): a centre-based
  // alignment leaves the rotation about that line poorly determined, so the
  // alignment takes it from the cameras' orientations (the median over the
  // images of the angle about the line that aligns each image's rotation).
  bool centers_nearly_collinear = false;
  double registered_fraction = 0;  // num_common_images / num_reference_images.
  std::vector<ImageComparison> images;  // Common images in reference id order.
  double median_rotation_error_deg = 0, mean_rotation_error_deg = 0, max_rotation_error_deg = 0;
  double median_center_error = 0, mean_center_error = 0, max_center_error = 0;
  double median_center_error_relative = 0;
  // Every reference pair (i < j by id): max(rotation, translation) error,
  // +inf when unregistered.
  size_t num_pairs = 0;
  std::vector<double> pair_errors_deg;
  double median_relative_rotation_error_deg = 0;     // Over pairs registered in both.
  double median_relative_translation_error_deg = 0;  // Over pairs registered in both.
  std::vector<double> auc_thresholds_deg;
  std::vector<double> auc;  // One per threshold, in [0, 1].
  // The model's own statistics.
  size_t num_points3D = 0;
  double mean_reprojection_error_px = 0;
  double mean_track_length = 0;
  std::optional<PointAccuracy> point_accuracy;  // With a rig truth.
};

// The pose AUC of the benchmarks above for each threshold: errors (degrees,
// +inf allowed) sorted, recall r_k = k / n, area under r(e) on [0, t] / t.
// 0 for no errors.
std::vector<double> PoseAuc(std::vector<double> errors_deg, const std::vector<double>& thresholds_deg);

// Compares `model` with `reference`. `truth` (optional, the rig's truth that
// `reference` comes from, with the depth maps of the common images) adds
// point accuracy: each model point, aligned, is compared with the true depth
// in every common image of its track, the smallest difference along the ray
// counting. False with the reason for an empty model or reference, no common
// image names, fewer than 3 common images for sim3 / se3, all reference
// centres at one place (no extent), or a failed alignment.
bool CompareModels(const Reconstruction& model, const Reconstruction& reference, const ModelComparisonOptions& options,
                   const RigTruth* truth, ModelComparison* comparison, std::string* error);

}  // namespace mvg
