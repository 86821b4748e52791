// Incremental Structure-from-Motion (COLMAP's IncrementalMapper design):
//
//   1. initial pair: verified pairs by inlier count (most first), the
//      two-view geometry re-estimated with the current cameras, kept if
//      CALIBRATED or PLANAR (never panoramic), with enough points whose
//      median triangulation angle reaches init_min_tri_angle_deg, and that
//      survive a two-view bundle adjustment;
//   2. next-best view: the unregistered images ranked by a visibility
//      pyramid over their keypoints that see triangulated points (more
//      points, better spread over the image first), registered by
//      EstimateAbsolutePose (P3P LO-RANSAC + Ceres refinement; focal length
//      and distortion too when the camera is not known yet); failed images
//      are tried again after the model grew, up to max_reg_trials times;
//   3. growth: the new image's keypoints continue the points3D their
//      correspondences observe or start new tracks (TriangulateTracks, with
//      its angle and reprojection filters), tracks are completed (and
//      merged) along the correspondence graph, local bundle adjustment around the new image,
//      observations filtered by reprojection error and points by
//      triangulation angle; when the model grew by global_ba_images_ratio,
//      every registered image is retriangulated and the whole model adjusted;
//   4. several models: when no image can be added, the model is closed and a
//      new one started from an initial pair among the images left.
//
// Input: the keypoints of every image (FeatureMatches::images; pairs are not
// used), the verified two-view geometries (their inlier matches form the
// correspondence graph), and a camera for every camera id. Output: the
// models, largest first, each holding only its registered images.
//
// Determinism: every random choice is seeded by MixSeed(seed, item), the
// parallel loops (candidate scoring, triangulation) write per-item slots,
// and bundle adjustment runs deterministic, so the models are byte-identical
// for any num_threads.
#pragma once

#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "lib/estimators/absolute_pose.h"
#include "lib/estimators/two_view_geometry.h"
#include "lib/optim/bundle_adjustment.h"
#include "lib/scene/features.h"
#include "lib/scene/reconstruction.h"
#include "lib/scene/two_view_geometry.h"
#include "lib/sfm/track_triangulation.h"

namespace mvg {

struct IncrementalMapperOptions {
  // Initial pair (COLMAP: init_min_num_inliers 100, init_min_tri_angle 16).
  int init_min_num_inliers = 100;
  double init_min_tri_angle_deg = 16;
  // Candidate pairs tried per attempt before the thresholds are relaxed.
  int init_max_pairs_tried = 50;
  // When no pair qualifies, both thresholds are halved up to this many times.
  int init_num_relaxations = 2;
  TwoViewGeometryOptions two_view;

  // Registration: absolute pose (COLMAP: abs_pose_max_error 12 px,
  // abs_pose_min_num_inliers 30, min inlier ratio 0.25).
  AbsolutePoseOptions abs_pose = DefaultAbsolutePoseOptions();
  int max_reg_trials = 3;
  // When no image registers by PnP: an image whose verified pair with a
  // registered image has this many inliers is registered from that pair's
  // relative pose, the baseline's length from the points3D it sees (at
  // least two_view_registration_min_points agreeing). COLMAP has no such
  // step; it keeps wide-baseline sequences with few three-view tracks in one
  // model.
  bool two_view_registration = true;
  int two_view_registration_min_inliers = 50;
  int two_view_registration_min_points = 6;

  // Triangulation of new tracks and the filters of the model.
  TrackTriangulationOptions triangulation = DefaultTriangulationOptions();
  double max_reprojection_error_px = 4;  // Observation filter (COLMAP filter_max_reproj_error).
  double min_tri_angle_deg = 1.5;        // Point filter (COLMAP filter_min_tri_angle).
  // Keypoints whose only correspondence is one keypoint that has no other
  // (a track of two views in the whole correspondence graph) start no point
  // (COLMAP's ignore_two_view_tracks); they still join points by completion
  // and merge. The initial pair triangulates all its inliers. Off: on the
  // Lund door it made the model 30% faster to build but no closer to the
  // reference (docs/sfm.md), and sparse orbits need their two-view points.
  bool ignore_two_view_tracks = false;
  // Track completion also merges two points joined by a correspondence when
  // the merged point reprojects within max_reprojection_error_px everywhere.
  bool merge_tracks = true;

  // Bundle adjustment: local around each new image (it and its
  // local_ba_num_images best-connected registered images free), global when
  // the model grew by global_ba_images_ratio since the last global one.
  int local_ba_num_images = 6;
  int local_ba_max_iterations = 25;
  // Points seen more often enter the local adjustment with their
  // observations in the local images only (COLMAP's 15); 0: every
  // observation of every local point.
  int local_ba_max_track_length = 15;
  double global_ba_images_ratio = 1.1;
  // Global adjustments while the model grows (and the initial pair's) stop
  // after this many iterations or at a relative cost change of 1e-5; the
  // final one runs up to global_ba_max_iterations to BundleAdjustmentOptions'
  // tolerances.
  int intermediate_ba_max_iterations = 10;
  int global_ba_max_iterations = 50;
  // Every adjustment weights an observation's residual by 1 / max(1, s), s
  // its keypoint's scale (sigma, px): SIFT's localization error grows in
  // proportion to the scale (median 0.065 s px on the rig's orbits), so this
  // is the maximum-likelihood weighting, where COLMAP weights all alike.
  // Keypoints without a shape weigh 1. The filters stay in pixels.
  bool weight_by_keypoint_scale = true;
  // When a model closes: retriangulation, track completion and merge, the
  // final global adjustment and the filters, repeated while a round changes
  // at least this fraction of the observations (COLMAP: 5 rounds, 0.0005).
  int final_max_refinements = 5;
  double final_refinement_min_change = 0.0005;
  // Intrinsics refined in bundle adjustment for the cameras not in
  // MapperInput::fixed_cameras: focal length and distortion (COLMAP's
  // default), and with two focal lengths, fy following fx at the ratio it
  // starts with (square pixels stay square; COLMAP refines them apart, and on
  // an orbit the ratio follows the noise: lib/optim/camera_manifold.h).
  CameraRefinement refine_cameras = {true, false, true, false};
  // A camera's intrinsics are refined only once at least this many
  // registered images use it (two views cannot fix a focal length).
  int min_images_for_camera_refinement = 3;

  // Models with fewer registered images are dropped (their images stay
  // available for later models).
  int min_model_size = 3;
  // A model that stops below this many images (or 0.8 of the images no kept
  // model has, if fewer) is set aside while other initial pairs are tried,
  // its images free for them, and kept at the end only if no kept model took
  // any of its images (COLMAP's min_model_size of 10, and its 0.8 rule).
  int provisional_model_size = 10;
  bool multiple_models = true;
  int max_num_models = 50;

  uint64_t seed = 0;
  int num_threads = 0;  // 0: every core; results do not depend on it.

  static AbsolutePoseOptions DefaultAbsolutePoseOptions();
  static TrackTriangulationOptions DefaultTriangulationOptions();
  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct MapperInput {
  const FeatureMatches* features = nullptr;             // Keypoints per image.
  const std::vector<TwoViewGeometry>* geometries = nullptr;  // Verified pairs.
  std::map<camera_t, Camera> cameras;                    // Every camera id of features.
  // Cameras whose focal length is known (calibrated, EXIF): not refined
  // during registration.
  std::set<camera_t> cameras_with_prior_focal_length;
  // Cameras whose intrinsics stay as given (known, --cameras without refinement).
  std::set<camera_t> fixed_cameras;
};

// One event of the run, for progress and the JSON log.
struct MapperEvent {
  enum class Kind {
    kInitialPair, kRegistered, kRegistrationFailed, kGlobalBundle, kModelClosed, kModelDropped, kModelSetAside
  };
  Kind kind = Kind::kRegistered;
  int model_index = 0;
  image_t image_id = kInvalidImageId;  // Registered or failed image; first of the pair.
  // Second image of the initial pair; for kRegistered, the registered image
  // of the pair it was registered from (kInvalidImageId: by PnP).
  image_t image_id2 = kInvalidImageId;
  size_t num_inliers = 0;               // PnP inliers or pair inliers.
  size_t num_registered = 0;            // Model size afterwards.
  size_t num_points3D = 0;
  double mean_reprojection_error_px = 0;
  double time_s = 0;                    // Since the start of the run.
};
const char* MapperEventName(MapperEvent::Kind kind);

struct MapperTimings {
  double initial_pair_s = 0, next_view_s = 0, registration_s = 0, triangulation_s = 0, local_ba_s = 0,
         global_ba_s = 0, filtering_s = 0, total_s = 0;
};

struct MapperResult {
  std::vector<Reconstruction> models;  // Largest first (ties: earlier first).
  std::vector<MapperEvent> events;
  MapperTimings timings;
  size_t num_images = 0;              // Images of the input.
  size_t num_pairs_with_inliers = 0;  // Geometries usable as edges.
};

// Runs the mapper. False with `error` when no model could be built: fewer
// than two images, no verified pair with inliers (unrelated or degenerate
// matches), or no initial pair that survives. Throws std::invalid_argument
// on programmer error (bad options, a geometry naming an unknown image, a
// missing camera). `on_event` (optional) is called from the calling thread.
bool RunIncrementalMapper(const IncrementalMapperOptions& options, const MapperInput& input, MapperResult* result,
                          std::string* error,
                          const std::function<void(const MapperEvent&, const Reconstruction&)>& on_event = nullptr);

}  // namespace mvg
