// The work of mvg-essential, mvg-pnp and mvg-triangulate on whole files'
// worth of data, kept in lib/ so tests reach it. Parallel over pairs or
// images only; every result depends on the item alone (its RANSAC seed is
// MixSeed(seed, item id)), so outputs are identical for any thread count.
// Data-dependent problems come back as values (false + error), never throws
// except on programmer error (bad options).
#pragma once

#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "lib/io/features.h"
#include "lib/scene/reconstruction.h"
#include "lib/estimators/absolute_pose.h"
#include "lib/sfm/track_triangulation.h"
#include "lib/sfm/tracks.h"
#include "lib/util/thread_pool.h"
#include "lib/estimators/two_view_geometry.h"

namespace mvg {

// Verifies every pair of `features`. Images whose camera_id is in `cameras`
// are calibrated; a pair with an uncalibrated image is verified with F and H
// only (requires method auto or 7pt, else that pair is DEGENERATE and
// `error` lists it). Returns one geometry per pair, in pair order.
std::vector<TwoViewGeometry> VerifyPairs(const TwoViewGeometryOptions& options, int num_threads,
                                         const FeatureMatches& features,
                                         const std::map<camera_t, Camera>& cameras,
                                         std::vector<TwoViewStats>* stats,
                                         const ProgressCallback& progress = nullptr);

// One pose per image of `images` (PnP + refinement), camera from `cameras`
// by the image's camera_id. False (with the image named) if a camera is
// missing.
bool RegisterCorrespondences(const AbsolutePoseOptions& options, int num_threads,
                             const std::vector<ImageCorrespondences>& images,
                             const std::map<camera_t, Camera>& cameras, std::vector<ImagePose>* poses,
                             std::string* error, const ProgressCallback& progress = nullptr);

// The 2D-3D correspondences of a new image: its keypoints matched to
// keypoints of model images (by name) that observe a point3D. A keypoint
// matched to several points3D keeps the first (pair order). Model images'
// points2D are indexed like their keypoints in `features`. keypoint_indices
// (optional) receives the new image's keypoint index of each correspondence.
ImageCorrespondences CorrespondencesToModel(const FeatureMatches& features, image_t image_id,
                                            const Reconstruction& reconstruction,
                                            const std::map<std::string, image_t>& model_image_by_name,
                                            std::vector<uint32_t>* keypoint_indices = nullptr);

// Registers the images of `features` that are not in the reconstruction
// (by name; restricted to `only_names` when not empty) and adds the
// successful ones with all their keypoints as points2D, the inliers linked
// to the points3D they observe. Cameras come from the model, else from
// `cameras` (added to the model). Poses of all attempted images are
// returned. False with an error for inconsistent input.
bool RegisterImagesIntoModel(const AbsolutePoseOptions& options, int num_threads,
                             const FeatureMatches& features, const std::map<camera_t, Camera>& cameras,
                             const std::set<std::string>& only_names, Reconstruction* reconstruction,
                             std::vector<ImagePose>* poses, std::string* error,
                             const ProgressCallback& progress = nullptr);

struct TriangulateJobOptions {
  TrackBuildOptions tracks;
  TrackTriangulationOptions triangulation;
  // Raw matches are kept if their Sampson error under the known relative
  // pose is below this (pixels, via the mean focal length of the pair).
  double max_epipolar_error_px = 4.0;
  // Remove the model's points3D first (else they are kept and continued).
  bool clear_points = false;

  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct TriangulateJobStats {
  size_t num_existing_points = 0;        // Kept from the model.
  size_t num_continued_observations = 0;  // New observations of kept points.
  size_t num_pairs = 0;
  size_t num_matches = 0;
  size_t num_kept_matches = 0;
  TrackBuildStats tracks;
  TrackTriangulationStats triangulation;
};

// Triangulates the matches (or, if `geometries` is not null, their inlier
// matches) between the reconstruction's images (by name) into new points3D.
// Existing points3D are kept and continued by the tracks that reach them (or
// removed first with clear_points). Images without points2D get the
// keypoints of `features`; otherwise the counts must agree. Pairs with an
// image missing from the model are skipped (counted in neither stats).
bool TriangulateModel(const TriangulateJobOptions& options, const FeatureMatches& features,
                      const std::vector<TwoViewGeometry>* geometries, Reconstruction* reconstruction,
                      TriangulateJobStats* stats, std::string* error);

}  // namespace mvg
