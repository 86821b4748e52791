#include "lib/sfm/incremental_mapper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <optional>
#include <stdexcept>

#include "lib/robust/sampler.h"
#include "lib/scene/correspondence_graph.h"
#include "lib/util/progress.h"
#include "lib/util/thread_pool.h"

namespace mvg {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

// Adds the time spent in a scope to one of the timings.
class ScopedTimer {
 public:
  explicit ScopedTimer(double* total) : total_(total), start_(Clock::now()) {}
  ~ScopedTimer() { *total_ += Seconds(start_); }

 private:
  double* total_;
  Clock::time_point start_;
};

uint64_t PairKey(image_t a, image_t b) { return (static_cast<uint64_t>(a) << 32) | b; }

// The largest angle (degrees) between the rays from two of the track's camera
// centres to the point.
double MaxTriangulationAngleDeg(const Reconstruction& model, const Point3D& point) {
  std::vector<Eigen::Vector3d> rays;
  rays.reserve(point.track.size());
  for (const TrackElement& e : point.track) {
    rays.push_back((point.xyz - model.images.at(e.image_id).CenterInWorld()).normalized());
  }
  double min_cos = 1;
  for (size_t i = 0; i < rays.size(); ++i) {
    for (size_t j = i + 1; j < rays.size(); ++j) min_cos = std::min(min_cos, rays[i].dot(rays[j]));
  }
  return std::acos(std::clamp(min_cos, -1.0, 1.0)) * 180.0 / M_PI;
}

// COLMAP's visibility pyramid: the image split into 2^l x 2^l cells for
// l = 1..kLevels; every occupied cell of level l adds 2^l, so points spread
// over the image outscore the same number bunched in one corner.
constexpr int kPyramidLevels = 6;
size_t PyramidScore(const std::vector<Eigen::Vector2d>& xy, double width, double height) {
  size_t score = 0;
  std::vector<char> occupied;
  for (int level = 1; level <= kPyramidLevels; ++level) {
    const int cells = 1 << level;
    occupied.assign(static_cast<size_t>(cells) * cells, 0);
    for (const Eigen::Vector2d& p : xy) {
      const int cx = std::clamp(static_cast<int>(p.x() / width * cells), 0, cells - 1);
      const int cy = std::clamp(static_cast<int>(p.y() / height * cells), 0, cells - 1);
      char& cell = occupied[static_cast<size_t>(cy) * cells + cx];
      if (!cell) {
        cell = 1;
        score += static_cast<size_t>(cells);
      }
    }
  }
  return score;
}

// Orders models largest first (stable sorts keep ties in order).
bool MoreImages(const Reconstruction& a, const Reconstruction& b) { return a.images.size() > b.images.size(); }

class Mapper {
 public:
  Mapper(const IncrementalMapperOptions& options, const MapperInput& input, MapperResult* result,
         const std::function<void(const MapperEvent&, const Reconstruction&)>& on_event)
      : options_(options), input_(input), result_(result), on_event_(on_event), start_(Clock::now()) {
    graph_ = BuildCorrespondenceGraph(*input.features, *input.geometries);
    cameras_ = input.cameras;
    if (options.weight_by_keypoint_scale) {
      for (const auto& [image_id, keypoints] : input.features->images) {
        if (!keypoints.has_shape) continue;
        std::vector<double>& weights = point2D_weights_[image_id];
        weights.reserve(keypoints.keypoints.size());
        for (const Keypoint& keypoint : keypoints.keypoints) {
          weights.push_back(1.0 / std::max(1.0, static_cast<double>(keypoint.scale)));
        }
      }
    }
    for (const TwoViewGeometry& g : *input.geometries) {
      if (!g.inlier_matches.empty()) {
        geometry_of_[PairKey(std::min(g.image_id1, g.image_id2), std::max(g.image_id1, g.image_id2))] = &g;
      }
    }
  }

  size_t NumPairsWithInliers() const { return geometry_of_.size(); }

  // Builds models until no initial pair is left. False when none was kept.
  // A model that stops short (below options_.provisional_model_size images,
  // or 0.8 of the images no kept model has, whichever is fewer) is set aside:
  // its images stay free, so a later initial pair elsewhere can grow a model
  // that takes them in too, and it is kept at the end only if no kept model
  // has any of its images. (An early pair of the wrong images can stop at 3:
  // on a 16-view orbit it used to keep 3 of the 16 away from the model of 13.)
  bool Run(std::string* error) {
    int model_index = 0;
    std::vector<Reconstruction> set_aside;
    while (static_cast<int>(result_->models.size()) < options_.max_num_models) {
      model_ = Reconstruction();
      failed_trials_.clear();
      tried_from_pair_.clear();
      if (!InitializeModel(model_index)) break;
      Grow(model_index);
      FinishModel();
      const size_t size = model_.images.size();
      const size_t free_images = input_.features->images.size() - used_in_model_.size();
      const size_t short_below = std::min(static_cast<size_t>(options_.provisional_model_size), free_images * 4 / 5);
      if (static_cast<int>(size) < options_.min_model_size) {
        Emit(MapperEvent::Kind::kModelDropped, model_index, kInvalidImageId, kInvalidImageId, 0);
      } else if (size < short_below) {
        Emit(MapperEvent::Kind::kModelSetAside, model_index, kInvalidImageId, kInvalidImageId, 0);
        for (const auto& [id, image] : model_.images) in_set_aside_model_.insert(id);
        set_aside.push_back(std::move(model_));
      } else {
        KeepModel(model_index++);
        if (!options_.multiple_models) break;
      }
      // Camera estimates made for a model start over for the images left
      // (cameras are shared only within a model).
      cameras_ = input_.cameras;
    }
    // The set-aside models no kept model overlaps, largest first.
    std::stable_sort(set_aside.begin(), set_aside.end(), MoreImages);
    for (Reconstruction& model : set_aside) {
      if (static_cast<int>(result_->models.size()) >= options_.max_num_models) break;
      if (!options_.multiple_models && !result_->models.empty()) break;
      const bool overlaps = std::any_of(model.images.begin(), model.images.end(),
                                        [&](const auto& entry) { return used_in_model_.count(entry.first) > 0; });
      if (overlaps) continue;
      model_ = std::move(model);
      KeepModel(model_index++);
    }
    std::stable_sort(result_->models.begin(), result_->models.end(), MoreImages);
    if (result_->models.empty()) {
      *error = tried_any_pair_
                   ? "no initial pair survived (" + std::to_string(num_pairs_tried_) +
                         " tried): the verified pairs are too few, too close (small triangulation angle), "
                         "panoramic or give models smaller than " +
                         std::to_string(options_.min_model_size) + " images"
                   : "no image pair has " + std::to_string(MinInitInliers(options_.init_num_relaxations)) +
                         " or more verified inliers (unrelated or degenerate images)";
      return false;
    }
    return true;
  }

 private:
  void KeepModel(int model_index) {
    // The adjustments do not validate the model (BaseBundleOptions): once
    // here instead, as a check of the mapper's own bookkeeping.
    const std::string problem = ValidateForBundleAdjustment(model_);
    if (!problem.empty()) throw std::logic_error("mapper: inconsistent model: " + problem);
    for (const auto& [id, image] : model_.images) used_in_model_.insert(id);
    Emit(MapperEvent::Kind::kModelClosed, model_index, kInvalidImageId, kInvalidImageId, 0);
    result_->models.push_back(std::move(model_));
  }

  int MinInitInliers(int relaxation) const {
    return std::max(options_.abs_pose.min_num_inliers, options_.init_min_num_inliers >> relaxation);
  }

  // ---- Initial pair --------------------------------------------------------

  bool InitializeModel(int model_index) {
    ScopedTimer timer(&result_->timings.initial_pair_s);
    for (int relaxation = 0; relaxation <= options_.init_num_relaxations; ++relaxation) {
      const size_t min_inliers = static_cast<size_t>(MinInitInliers(relaxation));
      const double min_angle_deg = options_.init_min_tri_angle_deg / (1 << relaxation);
      std::vector<const TwoViewGeometry*> candidates;
      for (const auto& [key, g] : geometry_of_) {
        if (used_in_model_.count(g->image_id1) || used_in_model_.count(g->image_id2)) continue;
        // Both in a set-aside model: that model again, at best.
        if (in_set_aside_model_.count(g->image_id1) && in_set_aside_model_.count(g->image_id2)) continue;
        if (tried_pairs_.count(key)) continue;
        if (g->inlier_matches.size() < min_inliers) continue;
        if (g->config == TwoViewConfig::kPanoramic || g->config == TwoViewConfig::kWatermark ||
            g->config == TwoViewConfig::kDegenerate) {
          continue;
        }
        candidates.push_back(g);
      }
      std::stable_sort(candidates.begin(), candidates.end(), [](const TwoViewGeometry* a, const TwoViewGeometry* b) {
        return a->inlier_matches.size() > b->inlier_matches.size();
      });
      // Pairs whose stored pose already gives the angle first (most inliers
      // first within each part): the close pairs with the most inliers would
      // use up the pairs tried otherwise.
      std::stable_partition(candidates.begin(), candidates.end(), [&](const TwoViewGeometry* g) {
        if (!StoredPoseUsable(*g)) return false;
        const ImageKeypoints& k1 = input_.features->images.at(g->image_id1);
        const ImageKeypoints& k2 = input_.features->images.at(g->image_id2);
        return SampledMedianTriAngleDeg(*g, cameras_.at(k1.camera_id), cameras_.at(k2.camera_id), k1, k2) >=
               min_angle_deg;
      });
      // Pairs whose sampled triangulation angle is too small are skipped
      // without counting against init_max_pairs_tried (a dense sequence has
      // hundreds of close pairs with the most inliers).
      int num_tried = 0;
      for (const TwoViewGeometry* g : candidates) {
        if (num_tried >= options_.init_max_pairs_tried) break;
        tried_any_pair_ = true;
        ++num_pairs_tried_;
        bool too_close = false;
        const bool ok = TryInitialPair(*g, min_inliers, min_angle_deg, &too_close);
        if (!too_close) ++num_tried;
        if (ok) {
          tried_pairs_.insert(PairKey(std::min(g->image_id1, g->image_id2), std::max(g->image_id1, g->image_id2)));
          Emit(MapperEvent::Kind::kInitialPair, model_index, g->image_id1, g->image_id2, g->inlier_matches.size());
          return true;
        }
        // A pair that failed at a strict level may pass a relaxed one.
        if (relaxation == options_.init_num_relaxations) {
          tried_pairs_.insert(PairKey(std::min(g->image_id1, g->image_id2), std::max(g->image_id1, g->image_id2)));
        }
      }
    }
    return false;
  }

  void AddImageToModel(image_t image_id, const Rigid3d& cam_from_world) {
    const ImageKeypoints& keypoints = input_.features->images.at(image_id);
    model_.cameras[keypoints.camera_id] = cameras_.at(keypoints.camera_id);
    Image image;
    image.image_id = image_id;
    image.name = keypoints.name;
    image.camera_id = keypoints.camera_id;
    image.cam_from_world = cam_from_world;
    image.points2D.resize(keypoints.keypoints.size());
    for (size_t k = 0; k < keypoints.keypoints.size(); ++k) image.points2D[k].xy = keypoints.keypoints[k].xy;
    model_.images[image_id] = std::move(image);
  }

  // Median triangulation angle (degrees) of up to kAngleSamples inliers of
  // `g` spread over its list, for g.cam2_from_cam1 and the cameras: the rays'
  // midpoint, then the angle between the rays from both centres to it; those
  // under the triangulation's minimum angle left out. 0 when none is left.
  static constexpr size_t kAngleSamples = 200;
  double SampledMedianTriAngleDeg(const TwoViewGeometry& g, const Camera& camera1, const Camera& camera2,
                                  const ImageKeypoints& k1, const ImageKeypoints& k2) const {
    const Eigen::Matrix3d cam1_from_cam2 = g.cam2_from_cam1.rotation.inverse().toRotationMatrix();
    const Eigen::Vector3d center2_in_cam1 = g.cam2_from_cam1.OriginOfBInA();
    const size_t n = g.inlier_matches.size();
    const size_t step = std::max<size_t>(1, n / kAngleSamples);
    std::vector<double> angles;
    for (size_t i = 0; i < n; i += step) {
      const FeatureMatch& m = g.inlier_matches[i];
      const Eigen::Vector3d ray1 = camera1.CamFromImg(k1.keypoints[m.point2D_idx1].xy).normalized();
      const Eigen::Vector3d ray2 = (cam1_from_cam2 * camera2.CamFromImg(k2.keypoints[m.point2D_idx2].xy)).normalized();
      // Closest points c1 + a ray1 and c2 + b ray2 (c1 = 0).
      const double d = ray1.dot(ray2), denom = 1 - d * d;
      if (denom < 1e-12) continue;
      const double e1 = ray1.dot(center2_in_cam1), e2 = ray2.dot(center2_in_cam1);
      const double a = (e1 - d * e2) / denom, b = (d * e1 - e2) / denom;
      const Eigen::Vector3d point = 0.5 * (a * ray1 + center2_in_cam1 + b * ray2);
      const Eigen::Vector3d to1 = point.normalized(), to2 = (point - center2_in_cam1).normalized();
      const double angle_deg = std::acos(std::clamp(to1.dot(to2), -1.0, 1.0)) * 180.0 / M_PI;
      // As TriangulateTracks drops those, before the full median is taken.
      if (angle_deg >= options_.triangulation.min_tri_angle_deg) angles.push_back(angle_deg);
    }
    if (angles.empty()) return 0;
    std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
    return angles[angles.size() / 2];
  }

  static bool StoredPoseUsable(const TwoViewGeometry& g) {
    return (g.config == TwoViewConfig::kCalibrated || g.config == TwoViewConfig::kPlanar) &&
           g.cam2_from_cam1.translation.norm() > 0.5;
  }

  // `too_close`: rejected by the sampled angle alone (cheap), before any
  // re-estimation or triangulation of all inliers.
  bool TryInitialPair(const TwoViewGeometry& stored, size_t min_inliers, double min_angle_deg, bool* too_close) {
    *too_close = false;
    // An earlier pair's failed model would count as registered images below
    // (and stop the stored geometry from being reused).
    model_ = Reconstruction();
    const image_t id1 = stored.image_id1, id2 = stored.image_id2;
    const ImageKeypoints& k1 = input_.features->images.at(id1);
    const ImageKeypoints& k2 = input_.features->images.at(id2);
    const Camera& camera1 = cameras_.at(k1.camera_id);
    const Camera& camera2 = cameras_.at(k2.camera_id);
    const bool stored_has_pose = StoredPoseUsable(stored);
    // The stored pose may come from other intrinsics (the angle scales about
    // as 1 / focal length): only a pair far below the minimum is skipped here.
    if (stored_has_pose) {
      const double angle_deg = SampledMedianTriAngleDeg(stored, camera1, camera2, k1, k2);
      if (angle_deg < 0.5 * min_angle_deg) {
        Log(2, "initial pair (%u, %u): sampled median triangulation angle %.2f deg (need %.2f)\n", id1, id2, angle_deg,
            min_angle_deg);
        *too_close = true;
        return false;
      }
    }
    std::vector<Eigen::Vector2d> xy1, xy2;
    for (const Keypoint& kp : k1.keypoints) xy1.push_back(kp.xy);
    for (const Keypoint& kp : k2.keypoints) xy2.push_back(kp.xy);
    // Re-estimated with the current cameras: the stored geometry may be
    // uncalibrated (F only) or made with other intrinsics.
    // A CALIBRATED geometry verified with the cameras' known focal lengths
    // is used as it is (COLMAP databases, --cameras).
    const bool reuse = stored.config == TwoViewConfig::kCalibrated &&
                       input_.cameras_with_prior_focal_length.count(k1.camera_id) &&
                       input_.cameras_with_prior_focal_length.count(k2.camera_id) &&
                       NumRegisteredWithCamera(k1.camera_id) == 0 && NumRegisteredWithCamera(k2.camera_id) == 0 &&
                       stored_has_pose;
    TwoViewGeometryOptions two_view = options_.two_view;
    two_view.ransac.random_seed = MixSeed(options_.seed, PairKey(id1, id2));
    two_view.min_num_inliers = static_cast<int>(std::min<size_t>(min_inliers, 1u << 30));
    const TwoViewGeometry g =
        reuse ? stored : EstimateTwoViewGeometry(two_view, &camera1, xy1, &camera2, xy2, stored.inlier_matches);
    if ((g.config != TwoViewConfig::kCalibrated && g.config != TwoViewConfig::kPlanar) ||
        g.inlier_matches.size() < min_inliers) {
      Log(2, "initial pair (%u, %u): re-estimated as %s with %zu inliers\n", id1, id2, TwoViewConfigName(g.config),
          g.inlier_matches.size());
      return false;
    }
    // A sample's median: rejected only well below the minimum (the full
    // check below decides near it).
    const double sampled_angle_deg = SampledMedianTriAngleDeg(g, camera1, camera2, k1, k2);
    if (sampled_angle_deg < 0.8 * min_angle_deg) {
      Log(2, "initial pair (%u, %u): sampled median triangulation angle %.2f deg (need %.2f)\n", id1, id2,
          sampled_angle_deg, min_angle_deg);
      *too_close = reuse;  // Cheap only when nothing was re-estimated.
      return false;
    }

    model_ = Reconstruction();
    AddImageToModel(id1, Rigid3d());
    AddImageToModel(id2, g.cam2_from_cam1);
    std::vector<std::vector<TrackElement>> tracks;
    // A keypoint matched twice (the first match wins, as in the
    // correspondence graph) would be two observations of one point2D.
    std::set<point2D_t> used1, used2;
    for (const FeatureMatch& m : g.inlier_matches) {
      if (!used1.insert(m.point2D_idx1).second || !used2.insert(m.point2D_idx2).second) continue;
      tracks.push_back({{id1, m.point2D_idx1}, {id2, m.point2D_idx2}});
    }
    TrackTriangulationOptions triangulation = options_.triangulation;
    triangulation.num_threads = options_.num_threads;
    TriangulateTracks(triangulation, tracks, &model_);
    if (model_.points3D.size() < min_inliers / 2 || MedianTriangulationAngleDeg() < min_angle_deg) {
      Log(2, "initial pair (%u, %u): %zu points3D, median triangulation angle %.2f deg (need %zu, %.2f)\n", id1, id2,
          model_.points3D.size(), MedianTriangulationAngleDeg(), min_inliers / 2, min_angle_deg);
      return false;
    }
    BundleAdjustmentOptions ba = BaseBundleOptions(options_.intermediate_ba_max_iterations);
    ba.refine_cameras = CameraRefinement{false, false, false};
    const BundleAdjustmentReport report = BundleAdjust(ba, &model_);
    if (!report.success) {
      Log(2, "initial pair (%u, %u): bundle adjustment failed: %s\n", id1, id2, report.message.c_str());
      return false;
    }
    FilterModel(nullptr);
    const bool ok = model_.points3D.size() >= min_inliers / 2 && MedianTriangulationAngleDeg() >= min_angle_deg;
    if (!ok) {
      Log(2, "initial pair (%u, %u): after bundle adjustment %zu points3D, median angle %.2f deg\n", id1, id2,
          model_.points3D.size(), MedianTriangulationAngleDeg());
    }
    return ok;
  }

  double MedianTriangulationAngleDeg() const {
    std::vector<double> angles;
    for (const auto& [id, point] : model_.points3D) angles.push_back(MaxTriangulationAngleDeg(model_, point));
    if (angles.empty()) return 0;
    std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
    return angles[angles.size() / 2];
  }

  // ---- Growth --------------------------------------------------------------

  void Grow(int model_index) {
    size_t num_at_last_global = model_.images.size();
    while (true) {
      std::vector<image_t> candidates;
      {
        ScopedTimer timer(&result_->timings.next_view_s);
        candidates = RankNextImages();
      }
      image_t registered = kInvalidImageId;
      for (image_t id : candidates) {
        size_t num_inliers = 0;
        bool ok;
        {
          ScopedTimer timer(&result_->timings.registration_s);
          ok = RegisterImage(id, &num_inliers);
        }
        if (ok) {
          registered = id;
          Emit(MapperEvent::Kind::kRegistered, model_index, id, kInvalidImageId, num_inliers);
          break;
        }
        ++failed_trials_[id];
        Emit(MapperEvent::Kind::kRegistrationFailed, model_index, id, kInvalidImageId, num_inliers);
      }
      if (registered == kInvalidImageId && options_.two_view_registration) {
        ScopedTimer timer(&result_->timings.registration_s);
        image_t neighbour = kInvalidImageId;
        size_t num_inliers = 0;
        registered = RegisterImageFromPair(&neighbour, &num_inliers);
        if (registered != kInvalidImageId) {
          Emit(MapperEvent::Kind::kRegistered, model_index, registered, neighbour, num_inliers);
        }
      }
      if (registered == kInvalidImageId) break;
      tried_from_pair_.clear();
      {
        ScopedTimer timer(&result_->timings.triangulation_s);
        TriangulateImage(registered);
      }
      // A global adjustment about to run makes the local one redundant.
      const bool global = model_.images.size() >= options_.global_ba_images_ratio * num_at_last_global;
      if (!global) LocalBundleAdjustment(registered);
      if (global) {
        {
          ScopedTimer timer(&result_->timings.filtering_s);
          CompleteTracks(PointsOf({registered}));
        }
        Retriangulate();
        GlobalBundleAdjustment(false);
        num_at_last_global = model_.images.size();
        Emit(MapperEvent::Kind::kGlobalBundle, model_index, kInvalidImageId, kInvalidImageId, 0);
      }
    }
  }

  // COLMAP's iterative global refinement: retriangulation, completion and
  // merge of every track, a global adjustment to convergence and the
  // filters, repeated while a round changes more than
  // final_refinement_min_change of the observations (at most
  // final_max_refinements rounds).
  void FinishModel() {
    if (model_.images.size() < 2) return;
    for (int round = 0; round < options_.final_max_refinements; ++round) {
      const size_t before = model_.NumObservations();
      Retriangulate();
      {
        ScopedTimer timer(&result_->timings.filtering_s);
        std::set<point3D_t> all;
        for (const auto& [id, point] : model_.points3D) all.insert(id);
        CompleteTracks(all);
      }
      const size_t added = model_.NumObservations() - std::min(before, model_.NumObservations());
      const size_t removed = GlobalBundleAdjustment(true);
      const double change = static_cast<double>(added + removed) / std::max<size_t>(1, before);
      Log(2, "final refinement %d: %zu observations added, %zu removed (%.4f%% of %zu)\n", round + 1, added, removed,
          100 * change, before);
      if (change < options_.final_refinement_min_change) break;
    }
  }

  std::set<point3D_t> PointsOf(const std::set<image_t>& image_ids) const {
    std::set<point3D_t> ids;
    for (image_t id : image_ids) {
      for (const Point2D& p : model_.images.at(id).points2D) {
        if (p.HasPoint3D()) ids.insert(p.point3D_id);
      }
    }
    return ids;
  }

  // Whether the observation is in a registered image and sees a point3D.
  point3D_t ObservedPoint(const TrackElement& e) const {
    const auto it = model_.images.find(e.image_id);
    if (it == model_.images.end()) return kInvalidPoint3DId;
    return it->second.points2D[e.point2D_idx].point3D_id;
  }

  // Unregistered images (not in an earlier model, not failed too often) that
  // see at least min_num_inliers points3D, best pyramid score first (ties by
  // number of points, then id).
  std::vector<image_t> RankNextImages() const {
    std::vector<image_t> ids;
    for (const auto& [id, keypoints] : input_.features->images) {
      if (model_.images.count(id) || used_in_model_.count(id)) continue;
      const auto failed = failed_trials_.find(id);
      if (failed != failed_trials_.end() && failed->second >= options_.max_reg_trials) continue;
      if (!graph_.ExistsImage(id) || graph_.NumObservationsForImage(id) == 0) continue;
      ids.push_back(id);
    }
    std::vector<size_t> scores(ids.size(), 0), counts(ids.size(), 0);
    ParallelFor(ids.size(), options_.num_threads, [&](size_t i) {
      const ImageKeypoints& keypoints = input_.features->images.at(ids[i]);
      const Camera& camera = cameras_.at(keypoints.camera_id);
      std::vector<Eigen::Vector2d> visible;
      for (point2D_t k = 0; k < keypoints.keypoints.size(); ++k) {
        for (const TrackElement& c : graph_.FindCorrespondences(ids[i], k)) {
          if (ObservedPoint(c) != kInvalidPoint3DId) {
            visible.push_back(keypoints.keypoints[k].xy);
            break;
          }
        }
      }
      counts[i] = visible.size();
      scores[i] = PyramidScore(visible, static_cast<double>(camera.width), static_cast<double>(camera.height));
    });
    std::vector<size_t> order;
    for (size_t i = 0; i < ids.size(); ++i) {
      if (counts[i] >= static_cast<size_t>(options_.abs_pose.min_num_inliers)) {
        order.push_back(i);
      } else if (counts[i] > 0) {
        Log(2, "image %u sees %zu points3D (fewer than %d): not tried\n", ids[i], counts[i],
            options_.abs_pose.min_num_inliers);
      }
    }
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return scores[a] != scores[b] ? scores[a] > scores[b] : counts[a] > counts[b];
    });
    std::vector<image_t> ranked;
    for (size_t i : order) ranked.push_back(ids[i]);
    return ranked;
  }

  size_t NumRegisteredWithCamera(camera_t camera_id) const {
    size_t n = 0;
    for (const auto& [id, image] : model_.images) n += image.camera_id == camera_id;
    return n;
  }

  bool RegisterImage(image_t image_id, size_t* num_inliers) {
    const ImageKeypoints& keypoints = input_.features->images.at(image_id);
    std::vector<Eigen::Vector2d> points2D;
    std::vector<Eigen::Vector3d> points3D;
    std::vector<point2D_t> point2D_of;
    std::vector<point3D_t> point3D_of;
    for (point2D_t k = 0; k < keypoints.keypoints.size(); ++k) {
      const size_t first = point3D_of.size();
      for (const TrackElement& c : graph_.FindCorrespondences(image_id, k)) {
        const point3D_t id = ObservedPoint(c);
        if (id == kInvalidPoint3DId) continue;
        if (std::find(point3D_of.begin() + first, point3D_of.end(), id) != point3D_of.end()) continue;
        points2D.push_back(keypoints.keypoints[k].xy);
        points3D.push_back(model_.points3D.at(id).xyz);
        point2D_of.push_back(k);
        point3D_of.push_back(id);
      }
    }
    *num_inliers = 0;
    if (points2D.size() < static_cast<size_t>(options_.abs_pose.min_num_inliers)) return false;
    const camera_t camera_id = keypoints.camera_id;
    const bool camera_new = NumRegisteredWithCamera(camera_id) == 0;
    AbsolutePoseOptions pose_options = options_.abs_pose;
    pose_options.ransac.random_seed =
        MixSeed(options_.seed, PairKey(image_id, static_cast<image_t>(failed_trials_.count(image_id) ? failed_trials_.at(image_id) : 0)));
    // A camera that no registered image uses yet is still a guess: its focal
    // length (and distortion) move with the pose, as COLMAP does.
    const bool refine_intrinsics = camera_new && !input_.fixed_cameras.count(camera_id) &&
                                   !input_.cameras_with_prior_focal_length.count(camera_id);
    pose_options.refine_focal_length = refine_intrinsics && options_.refine_cameras.focal_length;
    pose_options.refine_extra_params = refine_intrinsics && options_.refine_cameras.extra_params;
    pose_options.refine_aspect_ratio = options_.refine_cameras.aspect_ratio;
    const AbsolutePoseResult r = EstimateAbsolutePose(pose_options, cameras_.at(camera_id), points2D, points3D);
    *num_inliers = r.num_inliers;
    if (!r.success || r.num_inliers < static_cast<size_t>(options_.abs_pose.min_num_inliers) ||
        r.num_inliers < options_.abs_pose.ransac.min_inlier_ratio * points2D.size()) {
      return false;
    }
    if (camera_new) {
      cameras_[camera_id] = r.camera;
      cameras_[camera_id].camera_id = camera_id;
    }
    AddImageToModel(image_id, r.cam_from_world);
    // Link inliers, the closest reprojection first, each keypoint and each
    // point3D once.
    std::vector<std::pair<double, size_t>> by_error;
    for (size_t i = 0; i < r.inlier_mask.size(); ++i) {
      if (!r.inlier_mask[i]) continue;
      const TrackElement e{image_id, point2D_of[i]};
      by_error.push_back({model_.ReprojectionErrorPx(model_.points3D.at(point3D_of[i]), e), i});
    }
    std::sort(by_error.begin(), by_error.end());
    Image& image = model_.images.at(image_id);
    for (const auto& [err, i] : by_error) {
      Point2D& point2D = image.points2D[point2D_of[i]];
      if (point2D.HasPoint3D() || SeesPoint(image_id, point3D_of[i])) continue;
      AddObservation(point3D_of[i], {image_id, point2D_of[i]});
    }
    return true;
  }

  // Registration through the verified geometry with one registered image,
  // for images that see too few points3D for PnP (wide baselines, where few
  // tracks reach a third view): the relative pose re-estimated with the
  // current cameras gives the rotation and the direction of the centre, the
  // points3D the image does see give the one unknown left, the baseline's
  // length. Candidates: unregistered images with a camera already known
  // (used by a registered image, or a prior focal length), whose pair with a
  // registered image has at least two_view_registration_min_inliers, most
  // inliers first; the first whose scale is supported by at least
  // two_view_registration_min_points of its 2D-3D correspondences (within the
  // PnP threshold, and half of them) is added. Returns it, or kInvalidImageId.
  image_t RegisterImageFromPair(image_t* neighbour, size_t* num_inliers) {
    struct Candidate {
      size_t num_inliers;
      image_t image_id, registered_id;
      const TwoViewGeometry* geometry;
    };
    std::vector<Candidate> candidates;
    for (const auto& [key, g] : geometry_of_) {
      const bool reg1 = model_.images.count(g->image_id1) > 0, reg2 = model_.images.count(g->image_id2) > 0;
      if (reg1 == reg2) continue;
      const image_t new_id = reg1 ? g->image_id2 : g->image_id1;
      if (used_in_model_.count(new_id) || tried_from_pair_.count(key)) continue;
      if (g->inlier_matches.size() < static_cast<size_t>(options_.two_view_registration_min_inliers)) continue;
      if (g->config == TwoViewConfig::kPanoramic || g->config == TwoViewConfig::kWatermark ||
          g->config == TwoViewConfig::kDegenerate) {
        continue;
      }
      const camera_t camera_id = input_.features->images.at(new_id).camera_id;
      if (NumRegisteredWithCamera(camera_id) == 0 && !input_.cameras_with_prior_focal_length.count(camera_id)) continue;
      candidates.push_back({g->inlier_matches.size(), new_id, reg1 ? g->image_id1 : g->image_id2, g});
    }
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const Candidate& a, const Candidate& b) { return a.num_inliers > b.num_inliers; });
    for (const Candidate& c : candidates) {
      const image_t key_a = std::min(c.image_id, c.registered_id), key_b = std::max(c.image_id, c.registered_id);
      // Tried once per model size: the model it failed against may grow.
      tried_from_pair_.insert(PairKey(key_a, key_b));
      std::optional<Rigid3d> cam_from_world;
      std::vector<std::pair<point2D_t, point3D_t>> links;
      if (PoseFromPair(c.image_id, c.registered_id, *c.geometry, &cam_from_world, &links)) {
        AddImageToModel(c.image_id, *cam_from_world);
        for (const auto& [k, id] : links) {
          if (!model_.images.at(c.image_id).points2D[k].HasPoint3D() && !SeesPoint(c.image_id, id)) {
            AddObservation(id, {c.image_id, k});
          }
        }
        *neighbour = c.registered_id;
        *num_inliers = links.size();
        return c.image_id;
      }
    }
    return kInvalidImageId;
  }

  // cam_from_world of unregistered `image_id` from the geometry of its pair
  // with registered `registered_id`: new_from_registered = [R | s t], |t| = 1,
  // with s from the image's 2D-3D correspondences. For a point X (a =
  // R * registered_from_world * X, b = t) the ray r of its keypoint is
  // parallel to a + s b, so s = -((r x a).(r x b)) / |r x b|^2; the median
  // over the correspondences, then the mean over those reprojecting within
  // the PnP threshold. `links`: those inliers (keypoint, point3D).
  bool PoseFromPair(image_t image_id, image_t registered_id, const TwoViewGeometry& stored,
                    std::optional<Rigid3d>* cam_from_world, std::vector<std::pair<point2D_t, point3D_t>>* links) {
    const ImageKeypoints& k1 = input_.features->images.at(stored.image_id1);
    const ImageKeypoints& k2 = input_.features->images.at(stored.image_id2);
    std::vector<Eigen::Vector2d> xy1, xy2;
    for (const Keypoint& kp : k1.keypoints) xy1.push_back(kp.xy);
    for (const Keypoint& kp : k2.keypoints) xy2.push_back(kp.xy);
    TwoViewGeometryOptions two_view = options_.two_view;
    two_view.ransac.random_seed = MixSeed(options_.seed, PairKey(stored.image_id1, stored.image_id2));
    two_view.min_num_inliers = options_.two_view_registration_min_inliers;
    const TwoViewGeometry g = EstimateTwoViewGeometry(two_view, &cameras_.at(k1.camera_id), xy1,
                                                      &cameras_.at(k2.camera_id), xy2, stored.inlier_matches);
    if ((g.config != TwoViewConfig::kCalibrated && g.config != TwoViewConfig::kPlanar) ||
        g.inlier_matches.size() < static_cast<size_t>(options_.two_view_registration_min_inliers)) {
      Log(2, "image %u from pair with %u: re-estimated as %s with %zu inliers\n", image_id, registered_id,
          TwoViewConfigName(g.config), g.inlier_matches.size());
      return false;
    }
    const Rigid3d new_from_registered = stored.image_id1 == registered_id ? g.cam2_from_cam1 : g.cam2_from_cam1.Inverse();
    const Eigen::Vector3d direction = new_from_registered.translation.normalized();
    const Rigid3d& registered_from_world = model_.images.at(registered_id).cam_from_world;
    const ImageKeypoints& keypoints = input_.features->images.at(image_id);
    const Camera& camera = cameras_.at(keypoints.camera_id);
    struct Correspondence {
      point2D_t point2D_idx;
      point3D_t point3D_id;
      double scale;
    };
    std::vector<Correspondence> correspondences;
    for (point2D_t k = 0; k < keypoints.keypoints.size(); ++k) {
      for (const TrackElement& c : graph_.FindCorrespondences(image_id, k)) {
        const point3D_t id = ObservedPoint(c);
        if (id == kInvalidPoint3DId) continue;
        const Eigen::Vector3d ray = camera.CamFromImg(keypoints.keypoints[k].xy).normalized();
        const Eigen::Vector3d a = new_from_registered.rotation * (registered_from_world * model_.points3D.at(id).xyz);
        const Eigen::Vector3d rxb = ray.cross(direction);
        if (rxb.squaredNorm() < 1e-12) continue;
        correspondences.push_back({k, id, -ray.cross(a).dot(rxb) / rxb.squaredNorm()});
        break;
      }
    }
    if (correspondences.size() < static_cast<size_t>(options_.two_view_registration_min_points)) {
      Log(2, "image %u from pair with %u: %zu 2D-3D correspondences (fewer than %d)\n", image_id, registered_id,
          correspondences.size(), options_.two_view_registration_min_points);
      return false;
    }
    std::vector<double> scales;
    for (const Correspondence& c : correspondences) scales.push_back(c.scale);
    std::nth_element(scales.begin(), scales.begin() + scales.size() / 2, scales.end());
    double scale = scales[scales.size() / 2];
    // Twice: inliers of the median, then of their mean.
    for (int round = 0; round < 2 && scale > 0; ++round) {
      const Rigid3d candidate = Rigid3d(new_from_registered.rotation, scale * direction) * registered_from_world;
      links->clear();
      double sum = 0;
      for (const Correspondence& c : correspondences) {
        const Eigen::Vector3d point_in_cam = candidate * model_.points3D.at(c.point3D_id).xyz;
        const std::optional<Eigen::Vector2d> xy = camera.ImgFromCam(point_in_cam);
        if (point_in_cam.z() <= 0 || !xy ||
            (*xy - keypoints.keypoints[c.point2D_idx].xy).norm() > options_.abs_pose.max_error_px) {
          continue;
        }
        links->push_back({c.point2D_idx, c.point3D_id});
        sum += c.scale;
      }
      *cam_from_world = candidate;
      if (links->empty()) break;
      scale = sum / links->size();
    }
    const bool ok = scale > 0 && links->size() >= static_cast<size_t>(options_.two_view_registration_min_points) &&
                    2 * links->size() >= correspondences.size();
    Log(2, "image %u from pair with %u (%zu inliers): scale %.4g, %zu of %zu 2D-3D correspondences agree%s\n",
        image_id, registered_id, g.inlier_matches.size(), scale, links->size(), correspondences.size(),
        ok ? "" : ": not registered");
    if (ok) *cam_from_world = Rigid3d(new_from_registered.rotation, scale * direction) * registered_from_world;
    return ok;
  }

  bool SeesPoint(image_t image_id, point3D_t point3D_id) const {
    const auto& track = model_.points3D.at(point3D_id).track;
    return std::any_of(track.begin(), track.end(), [&](const TrackElement& t) { return t.image_id == image_id; });
  }

  void AddObservation(point3D_t point3D_id, const TrackElement& e) {
    model_.images.at(e.image_id).points2D[e.point2D_idx].point3D_id = point3D_id;
    model_.points3D.at(point3D_id).track.push_back(e);
  }

  // The keypoints of `image_id` without a point3D: each continues the point
  // its correspondences in registered images observe (the one reprojecting
  // closest, within max_reprojection_error_px), or else starts a new track
  // with those correspondences that have no point yet. New tracks go through
  // TriangulateTracks (angle, reprojection and cheirality filters). Returns
  // the points3D touched.
  std::set<point3D_t> TriangulateImage(image_t image_id) {
    std::set<point3D_t> touched;
    std::vector<std::vector<TrackElement>> tracks;
    const size_t num_points2D = model_.images.at(image_id).points2D.size();
    for (point2D_t k = 0; k < num_points2D; ++k) {
      if (model_.images.at(image_id).points2D[k].HasPoint3D()) continue;
      const TrackElement self{image_id, k};
      std::vector<TrackElement> track = {self};
      point3D_t best = kInvalidPoint3DId;
      double best_error = options_.max_reprojection_error_px;
      for (const TrackElement& c : graph_.FindCorrespondences(image_id, k)) {
        if (!model_.images.count(c.image_id)) continue;
        const point3D_t id = ObservedPoint(c);
        if (id == kInvalidPoint3DId) {
          track.push_back(c);
          continue;
        }
        if (SeesPoint(image_id, id)) continue;
        const double error = model_.ReprojectionErrorPx(model_.points3D.at(id), self);
        if (error <= best_error) {
          best_error = error;
          best = id;
        }
      }
      if (best != kInvalidPoint3DId) {
        AddObservation(best, self);
        touched.insert(best);
      } else if (track.size() >= 2 && !(options_.ignore_two_view_tracks && IsTwoViewObservation(self))) {
        std::sort(track.begin(), track.end(), [](const TrackElement& a, const TrackElement& b) {
          return a.image_id != b.image_id ? a.image_id < b.image_id : a.point2D_idx < b.point2D_idx;
        });
        tracks.push_back(std::move(track));
      }
    }
    const point3D_t first_new = model_.points3D.empty() ? 0 : model_.points3D.rbegin()->first + 1;
    TrackTriangulationOptions triangulation = options_.triangulation;
    triangulation.num_threads = options_.num_threads;
    TriangulateTracks(triangulation, tracks, &model_);
    for (auto it = model_.points3D.lower_bound(first_new); it != model_.points3D.end(); ++it) touched.insert(it->first);
    CompleteTracks(touched);
    return touched;
  }

  // Whether the keypoint and its one correspondence see only each other.
  bool IsTwoViewObservation(const TrackElement& e) const {
    const std::vector<TrackElement>& corrs = graph_.FindCorrespondences(e.image_id, e.point2D_idx);
    return corrs.size() == 1 && graph_.FindCorrespondences(corrs[0].image_id, corrs[0].point2D_idx).size() == 1;
  }

  // Extends the given points along the correspondence graph: every
  // correspondence of a track element, in a registered image the point is not
  // seen in, on a keypoint without a point3D, joins the point if it
  // reprojects within max_reprojection_error_px (repeated until nothing
  // joins: the graph's transitive closure).
  size_t CompleteTracks(const std::set<point3D_t>& point3D_ids) {
    size_t added = 0;
    for (point3D_t id : point3D_ids) {
      if (!model_.points3D.count(id)) continue;
      for (size_t t = 0; t < model_.points3D.at(id).track.size(); ++t) {
        const TrackElement e = model_.points3D.at(id).track[t];
        for (const TrackElement& c : graph_.FindCorrespondences(e.image_id, e.point2D_idx)) {
          const auto image = model_.images.find(c.image_id);
          if (image == model_.images.end()) continue;
          const point3D_t other = image->second.points2D[c.point2D_idx].point3D_id;
          if (other != kInvalidPoint3DId) {
            if (other != id && options_.merge_tracks) MergePoints(id, other);
            continue;
          }
          if (SeesPoint(c.image_id, id)) continue;
          if (model_.ReprojectionErrorPx(model_.points3D.at(id), c) > options_.max_reprojection_error_px) continue;
          AddObservation(id, c);
          ++added;
        }
      }
    }
    return added;
  }

  // COLMAP's track merge: two points joined by a correspondence become one
  // when no image sees both and every observation of both reprojects within
  // max_reprojection_error_px from their track-length-weighted mean position.
  // `keep` survives (the other's observations move to it).
  bool MergePoints(point3D_t keep, point3D_t other) {
    const Point3D& a = model_.points3D.at(keep);
    const Point3D& b = model_.points3D.at(other);
    for (const TrackElement& e : b.track) {
      if (SeesPoint(e.image_id, keep)) return false;
    }
    Point3D merged;
    merged.xyz = (a.xyz * static_cast<double>(a.track.size()) + b.xyz * static_cast<double>(b.track.size())) /
                 static_cast<double>(a.track.size() + b.track.size());
    merged.track = a.track;
    merged.track.insert(merged.track.end(), b.track.begin(), b.track.end());
    for (const TrackElement& e : merged.track) {
      if (model_.ReprojectionErrorPx(merged, e) > options_.max_reprojection_error_px) return false;
    }
    const std::vector<TrackElement> moved = b.track;
    model_.DeletePoint3D(other);
    Point3D& kept = model_.points3D.at(keep);
    kept.xyz = merged.xyz;
    for (const TrackElement& e : moved) AddObservation(keep, e);
    return true;
  }

  // Every registered image's keypoints without a point3D, again (tracks that
  // could not be triangulated when their images were added, or whose
  // observations were filtered out since).
  void Retriangulate() {
    ScopedTimer timer(&result_->timings.triangulation_s);
    std::vector<image_t> ids;
    for (const auto& [id, image] : model_.images) ids.push_back(id);
    for (image_t id : ids) TriangulateImage(id);
  }

  BundleAdjustmentOptions BaseBundleOptions(int max_iterations) const {
    BundleAdjustmentOptions ba;
    // COLMAP's choice: a robust loss while a new image's observations are
    // still unfiltered (local), squared errors once the filters ran (global).
    ba.loss = BundleLoss::kSoftL1;
    ba.loss_scale_px = 1.0;
    ba.max_num_iterations = max_iterations;
    ba.function_tolerance = 1e-5;
    ba.parameter_tolerance = 1e-8;
    // Our LM with a dense reduced camera system (lib/optim/schur_lm.h):
    // deterministic on every thread; problems of more than 200 images go to
    // Ceres on one thread.
    ba.minimizer = BundleMinimizer::kSchurLm;
    ba.deterministic = true;
    ba.num_threads = options_.num_threads;
    ba.extended_precision_report = false;
    ba.validate_input = false;  // KeepModel checks the model.
    if (!point2D_weights_.empty()) ba.point2D_weights = &point2D_weights_;
    ba.refine_cameras = options_.refine_cameras;
    for (const auto& [camera_id, camera] : model_.cameras) {
      if (input_.fixed_cameras.count(camera_id) ||
          NumRegisteredWithCamera(camera_id) < static_cast<size_t>(options_.min_images_for_camera_refinement)) {
        ba.per_camera[camera_id] = CameraRefinement{false, false, false};
      }
    }
    return ba;
  }

  // The new image and the registered images sharing most points with it.
  void LocalBundleAdjustment(image_t image_id) {
    std::map<image_t, size_t> shared;
    for (const Point2D& p : model_.images.at(image_id).points2D) {
      if (!p.HasPoint3D()) continue;
      for (const TrackElement& e : model_.points3D.at(p.point3D_id).track) {
        if (e.image_id != image_id) ++shared[e.image_id];
      }
    }
    std::vector<std::pair<size_t, image_t>> ranked;
    for (const auto& [id, n] : shared) ranked.push_back({n, id});
    std::stable_sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    BundleAdjustmentOptions ba = BaseBundleOptions(options_.local_ba_max_iterations);
    ba.local_image_ids.insert(image_id);
    local_order_.clear();
    for (size_t i = 0; i < ranked.size() && static_cast<int>(i) < options_.local_ba_num_images; ++i) {
      ba.local_image_ids.insert(ranked[i].second);
      local_order_.push_back(ranked[i].second);
    }
    // With every image local the gauge would be free: a plain global
    // adjustment then (its own gauge fixing).
    if (ba.local_image_ids.size() == model_.images.size()) ba.local_image_ids.clear();
    {
      ScopedTimer timer(&result_->timings.local_ba_s);
      if (ba.local_image_ids.empty() || options_.local_ba_max_track_length <= 0) {
        LogBundle("local", BundleAdjust(ba, &model_));
      } else {
        AdjustLocalProblem(ba);
      }
      SyncCameras();
    }
    const std::set<point3D_t> local_points = PointsOf(ba.local_image_ids);
    ScopedTimer timer(&result_->timings.filtering_s);
    CompleteTracks(local_points);
    FilterModel(ba.local_image_ids.empty() ? nullptr : &local_points);
  }

  // The local adjustment after COLMAP's: a point of the local images with
  // a short track (at most local_ba_max_track_length observations) is free
  // and enters with all of them, the other images holding their poses; a
  // long-tracked point, stable already, enters with its observations in the
  // local images only (COLMAP: "adding them would slow down the local bundle
  // adjustment significantly"; on a 100-view orbit whose points are seen by
  // 50 views, most of the problem), and held constant (COLMAP lets it move
  // with the local images alone, which on that orbit doubled the model's
  // error until the next global adjustment). Solved on a
  // copy of just that part of the model (lib/optim adds every observation of
  // a point), the gauge held by the constant images, or by the two local
  // images sharing most points with the new one when fewer than two are
  // constant; poses, points and cameras are copied back.
  void AdjustLocalProblem(BundleAdjustmentOptions ba) {
    const std::set<image_t> local = ba.local_image_ids;
    ba.local_image_ids.clear();
    Reconstruction sub;
    std::set<image_t> constant;
    auto add_image = [&](image_t id) {
      if (sub.images.count(id)) return;
      Image image = model_.images.at(id);
      for (Point2D& p : image.points2D) p.point3D_id = kInvalidPoint3DId;
      sub.cameras[image.camera_id] = model_.cameras.at(image.camera_id);
      sub.images[id] = std::move(image);
    };
    for (image_t id : local) add_image(id);
    for (point3D_t point3D_id : PointsOf(local)) {
      const Point3D& point = model_.points3D.at(point3D_id);
      Point3D copy;
      copy.xyz = point.xyz;
      const bool all = point.track.size() <= static_cast<size_t>(options_.local_ba_max_track_length);
      for (const TrackElement& e : point.track) {
        if (!all && !local.count(e.image_id)) continue;
        copy.track.push_back(e);
      }
      if (copy.track.size() < 2) continue;
      if (!all) ba.fixed_point3D_ids.insert(point3D_id);
      for (const TrackElement& e : copy.track) {
        if (!local.count(e.image_id)) {
          add_image(e.image_id);
          constant.insert(e.image_id);
        }
        sub.images.at(e.image_id).points2D[e.point2D_idx].point3D_id = point3D_id;
      }
      sub.points3D[point3D_id] = std::move(copy);
    }
    // Fewer than two constant images leave the similarity gauge free: the
    // local images other than the new one that share most points with it
    // hold it then (COLMAP holds two local images as well).
    for (image_t id : ba.fixed_image_ids) constant.insert(id);
    if (constant.size() < 2) {
      for (image_t id : local_order_) {
        if (constant.size() >= 2) break;
        constant.insert(id);
      }
    }
    ba.fixed_image_ids = constant;
    // As in lib/optim's local mode: a camera no local image uses stays.
    std::set<camera_t> local_cameras;
    for (image_t id : local) local_cameras.insert(model_.images.at(id).camera_id);
    for (const auto& [camera_id, camera] : sub.cameras) {
      if (!local_cameras.count(camera_id)) ba.per_camera[camera_id] = CameraRefinement{false, false, false};
    }
    LogBundle("local", BundleAdjust(ba, &sub));
    for (image_t id : local) model_.images.at(id).cam_from_world = sub.images.at(id).cam_from_world;
    for (const auto& [point3D_id, point] : sub.points3D) model_.points3D.at(point3D_id).xyz = point.xyz;
    for (const auto& [camera_id, camera] : sub.cameras) model_.cameras[camera_id] = camera;
  }

  // Intermediate adjustments stop early (the next one continues); the final
  // one runs to the tolerances of BundleAdjustmentOptions.
  // Returns the observations the filters removed.
  size_t GlobalBundleAdjustment(bool final) {
    size_t total_removed = 0;
    for (int round = 0; round < 2; ++round) {
      BundleAdjustmentOptions ba =
          BaseBundleOptions(final ? options_.global_ba_max_iterations : options_.intermediate_ba_max_iterations);
      ba.loss = BundleLoss::kTrivial;
      if (final) {
        const BundleAdjustmentOptions defaults;
        ba.function_tolerance = defaults.function_tolerance;
        ba.parameter_tolerance = defaults.parameter_tolerance;
      }
      {
        ScopedTimer timer(&result_->timings.global_ba_s);
        LogBundle(final ? "final" : "global", BundleAdjust(ba, &model_));
        SyncCameras();
      }
      ScopedTimer timer(&result_->timings.filtering_s);
      const size_t before = model_.NumObservations();
      const size_t removed = FilterModel(nullptr);
      total_removed += removed;
      // COLMAP repeats the global adjustment while filtering changes the
      // model; an intermediate one is continued by the next anyway.
      if (!final || removed < 0.001 * before) break;
    }
    return total_removed;
  }

  static void LogBundle(const char* what, const BundleAdjustmentReport& r) {
    Log(2, "%s bundle adjustment: %zu images, %zu points3D, %d iterations, rms %.3f -> %.3f px, %.2f s (%s)\n", what,
        r.num_images, r.num_points3D, r.num_iterations, r.initial_rms_px, r.final_rms_px, r.time_s,
        r.termination.c_str());
  }

  void SyncCameras() {
    for (const auto& [id, camera] : model_.cameras) cameras_[id] = camera;
  }

  // Observations reprojecting farther than max_reprojection_error_px (or
  // behind their camera) and points whose largest triangulation angle is
  // below min_tri_angle_deg; only among `point3D_ids` when given. Returns the
  // observations removed.
  size_t FilterModel(const std::set<point3D_t>* point3D_ids) {
    size_t removed = 0;
    std::vector<point3D_t> ids;
    if (point3D_ids != nullptr) {
      ids.assign(point3D_ids->begin(), point3D_ids->end());
    } else {
      for (const auto& [id, point] : model_.points3D) ids.push_back(id);
    }
    for (point3D_t id : ids) {
      auto it = model_.points3D.find(id);
      if (it == model_.points3D.end()) continue;
      Point3D& point = it->second;
      std::vector<TrackElement> kept;
      for (const TrackElement& e : point.track) {
        if (model_.ReprojectionErrorPx(point, e) <= options_.max_reprojection_error_px) {
          kept.push_back(e);
        } else {
          model_.images.at(e.image_id).points2D[e.point2D_idx].point3D_id = kInvalidPoint3DId;
          ++removed;
        }
      }
      point.track = std::move(kept);
      if (point.track.size() < 2 || MaxTriangulationAngleDeg(model_, point) < options_.min_tri_angle_deg) {
        removed += point.track.size();
        model_.DeletePoint3D(id);
      }
    }
    return removed;
  }

  void Emit(MapperEvent::Kind kind, int model_index, image_t id1, image_t id2, size_t num_inliers) {
    MapperEvent event;
    event.kind = kind;
    event.model_index = model_index;
    event.image_id = id1;
    event.image_id2 = id2;
    event.num_inliers = num_inliers;
    event.num_registered = model_.images.size();
    event.num_points3D = model_.points3D.size();
    if (kind != MapperEvent::Kind::kRegistrationFailed) {
      double sum = 0;
      size_t n = 0;
      for (const auto& [id, point] : model_.points3D) {
        for (const TrackElement& e : point.track) {
          sum += model_.ReprojectionErrorPx(point, e);
          ++n;
        }
      }
      event.mean_reprojection_error_px = n ? sum / n : 0;
    }
    event.time_s = Seconds(start_);
    result_->events.push_back(event);
    if (on_event_) on_event_(event, model_);
  }

  const IncrementalMapperOptions& options_;
  const MapperInput& input_;
  MapperResult* result_;
  std::function<void(const MapperEvent&, const Reconstruction&)> on_event_;
  Clock::time_point start_;

  CorrespondenceGraph graph_;
  std::map<uint64_t, const TwoViewGeometry*> geometry_of_;  // (smaller id, larger id) -> geometry with inliers.
  std::map<camera_t, Camera> cameras_;                       // Current estimates.
  // 1 / max(1, scale) per keypoint (weight_by_keypoint_scale), for every
  // adjustment; a local adjustment's copy of the model keeps the image ids
  // and keypoint indices, so the same map serves it.
  std::map<image_t, std::vector<double>> point2D_weights_;
  std::set<image_t> used_in_model_;
  std::set<image_t> in_set_aside_model_;  // Images of the models Run set aside.
  std::set<uint64_t> tried_pairs_;
  std::set<uint64_t> tried_from_pair_;  // Pairs tried by RegisterImageFromPair since the model last grew.
  bool tried_any_pair_ = false;
  size_t num_pairs_tried_ = 0;

  Reconstruction model_;
  std::map<image_t, int> failed_trials_;
  std::vector<image_t> local_order_;  // The last local adjustment's other images, most shared points first.
};

}  // namespace

AbsolutePoseOptions IncrementalMapperOptions::DefaultAbsolutePoseOptions() {
  AbsolutePoseOptions options;
  options.max_error_px = 12;
  options.min_num_inliers = 30;
  options.ransac.min_inlier_ratio = 0.25;
  return options;
}

TrackTriangulationOptions IncrementalMapperOptions::DefaultTriangulationOptions() {
  TrackTriangulationOptions options;
  options.min_tri_angle_deg = 1.5;
  options.max_reprojection_error_px = 4;
  // Bundle adjustment refines every point right after: a Ceres solve per
  // new point here would only cost time.
  options.refine = false;
  return options;
}

void IncrementalMapperOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("IncrementalMapperOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (init_min_num_inliers < 8) fail("init_min_num_inliers must be >= 8", init_min_num_inliers);
  if (!(init_min_tri_angle_deg >= 0 && init_min_tri_angle_deg < 90))
    fail("init_min_tri_angle_deg must be in [0, 90)", init_min_tri_angle_deg);
  if (init_max_pairs_tried < 1) fail("init_max_pairs_tried must be >= 1", init_max_pairs_tried);
  if (init_num_relaxations < 0 || init_num_relaxations > 8)
    fail("init_num_relaxations must be in [0, 8]", init_num_relaxations);
  if (max_reg_trials < 1) fail("max_reg_trials must be >= 1", max_reg_trials);
  if (two_view_registration_min_inliers < 8)
    fail("two_view_registration_min_inliers must be >= 8", two_view_registration_min_inliers);
  if (two_view_registration_min_points < 1)
    fail("two_view_registration_min_points must be >= 1", two_view_registration_min_points);
  if (!(max_reprojection_error_px > 0) || !std::isfinite(max_reprojection_error_px))
    fail("max_reprojection_error_px must be > 0", max_reprojection_error_px);
  if (!(min_tri_angle_deg >= 0 && min_tri_angle_deg < 90)) fail("min_tri_angle_deg must be in [0, 90)", min_tri_angle_deg);
  if (local_ba_num_images < 0) fail("local_ba_num_images must be >= 0", local_ba_num_images);
  if (local_ba_max_iterations < 1) fail("local_ba_max_iterations must be >= 1", local_ba_max_iterations);
  if (local_ba_max_track_length < 0) fail("local_ba_max_track_length must be >= 0", local_ba_max_track_length);
  if (!(global_ba_images_ratio >= 1)) fail("global_ba_images_ratio must be >= 1", global_ba_images_ratio);
  if (global_ba_max_iterations < 1) fail("global_ba_max_iterations must be >= 1", global_ba_max_iterations);
  if (final_max_refinements < 1) fail("final_max_refinements must be >= 1", final_max_refinements);
  if (!(final_refinement_min_change >= 0)) fail("final_refinement_min_change must be >= 0", final_refinement_min_change);
  if (intermediate_ba_max_iterations < 1)
    fail("intermediate_ba_max_iterations must be >= 1", intermediate_ba_max_iterations);
  if (min_images_for_camera_refinement < 1)
    fail("min_images_for_camera_refinement must be >= 1", min_images_for_camera_refinement);
  if (min_model_size < 2) fail("min_model_size must be >= 2", min_model_size);
  if (provisional_model_size < 2) fail("provisional_model_size must be >= 2", provisional_model_size);
  if (max_num_models < 1) fail("max_num_models must be >= 1", max_num_models);
  if (num_threads < 0) fail("num_threads must be >= 0", num_threads);
  two_view.Check();
  abs_pose.Check();
  triangulation.Check();
}

const char* MapperEventName(MapperEvent::Kind kind) {
  switch (kind) {
    case MapperEvent::Kind::kInitialPair: return "initial_pair";
    case MapperEvent::Kind::kRegistered: return "registered";
    case MapperEvent::Kind::kRegistrationFailed: return "registration_failed";
    case MapperEvent::Kind::kGlobalBundle: return "global_bundle";
    case MapperEvent::Kind::kModelClosed: return "model_closed";
    case MapperEvent::Kind::kModelDropped: return "model_dropped";
    case MapperEvent::Kind::kModelSetAside: return "model_set_aside";
  }
  return "?";
}

bool RunIncrementalMapper(const IncrementalMapperOptions& options, const MapperInput& input, MapperResult* result,
                          std::string* error,
                          const std::function<void(const MapperEvent&, const Reconstruction&)>& on_event) {
  options.Check();
  if (input.features == nullptr || input.geometries == nullptr) {
    throw std::invalid_argument("RunIncrementalMapper: features and geometries are required");
  }
  for (const auto& [id, image] : input.features->images) {
    if (!input.cameras.count(image.camera_id)) {
      throw std::invalid_argument("RunIncrementalMapper: image " + image.name + " has camera " +
                                  std::to_string(image.camera_id) + " which is not in the cameras");
    }
  }
  *result = MapperResult();
  result->num_images = input.features->images.size();
  const auto start = Clock::now();
  if (input.features->images.size() < 2) {
    *error = "structure from motion needs at least two images (got " +
             std::to_string(input.features->images.size()) + ")";
    return false;
  }
  Mapper mapper(options, input, result, on_event);
  result->num_pairs_with_inliers = mapper.NumPairsWithInliers();
  if (result->num_pairs_with_inliers == 0) {
    *error = "no image pair has verified matches (" + std::to_string(input.geometries->size()) +
             " pairs, all degenerate or without inliers): the images are unrelated or the matches degenerate";
    return false;
  }
  const bool ok = mapper.Run(error);
  result->timings.total_s = Seconds(start);
  return ok;
}

}  // namespace mvg
