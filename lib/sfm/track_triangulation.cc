#include "lib/sfm/track_triangulation.h"

#include "lib/util/thread_pool.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <thread>

#include "lib/optim/refine.h"
#include "lib/solvers/triangulation.h"

namespace mvg {
namespace {

struct View {
  const Camera* camera = nullptr;
  Rigid3d cam_from_world;
  Eigen::Matrix3x4d P;
  Eigen::Vector2d xy;          // Pixels.
  Eigen::Vector2d normalized;  // Undistorted, normalized plane.
  Eigen::Vector3d center;
  TrackElement element;
};

enum class Outcome { kPoint, kFailed, kCheirality, kReprojection, kAngle };

struct TrackResult {
  Outcome outcome = Outcome::kFailed;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::vector<TrackElement> track;
  double mean_error_px = 0;
  size_t num_dropped = 0;
};

std::optional<Eigen::Vector3d> Triangulate(TriangulationMethod method, const std::vector<View>& views) {
  std::vector<Eigen::Matrix3x4d> Ps;
  std::vector<Eigen::Vector2d> points;
  for (const View& v : views) {
    Ps.push_back(v.P);
    points.push_back(v.normalized);
  }
  Eigen::Vector3d X;
  bool ok = false;
  if (method == TriangulationMethod::kMidpoint) {
    ok = TriangulateMidpoint(Ps, points, &X);
  } else if (method == TriangulationMethod::kOptimal && views.size() == 2) {
    ok = TriangulateOptimal(Ps[0], Ps[1], points[0], points[1], &X);
  } else {
    ok = TriangulateDlt(Ps, points, &X);
  }
  if (!ok || !X.allFinite()) return std::nullopt;
  return X;
}

double ReprojectionErrorPx(const View& view, const Eigen::Vector3d& X) {
  const Eigen::Vector3d in_cam = view.cam_from_world * X;
  if (!(in_cam.z() > 0)) return std::numeric_limits<double>::infinity();
  const auto xy = view.camera->ImgFromCam(in_cam);
  if (!xy) return std::numeric_limits<double>::infinity();
  return (*xy - view.xy).norm();
}

// ReprojectionErrorPx of X in every view.
std::vector<double> ReprojectionErrorsPx(const std::vector<View>& views, const Eigen::Vector3d& X) {
  std::vector<double> errors;
  errors.reserve(views.size());
  for (const View& v : views) errors.push_back(ReprojectionErrorPx(v, X));
  return errors;
}

// RefinePoint3D over the views' cameras, poses and observations.
bool Refine(const RefineOptions& refine, const std::vector<View>& views, Eigen::Vector3d* X) {
  std::vector<const Camera*> cameras;
  std::vector<Rigid3d> poses;
  std::vector<Eigen::Vector2d> xys;
  for (const View& v : views) {
    cameras.push_back(v.camera);
    poses.push_back(v.cam_from_world);
    xys.push_back(v.xy);
  }
  return RefinePoint3D(refine, cameras, poses, xys, X);
}

TrackResult TriangulateOne(const TrackTriangulationOptions& options, std::vector<View> views) {
  TrackResult result;
  Eigen::Vector3d X;
  std::vector<double> errors;
  while (true) {
    const auto triangulated = Triangulate(options.method, views);
    if (!triangulated) {
      result.outcome = Outcome::kFailed;
      return result;
    }
    X = *triangulated;
    if (options.refine) {
      RefineOptions refine;
      refine.loss = LossFunctionType::kHuber;
      refine.loss_scale = options.max_reprojection_error_px / 2;
      refine.max_num_iterations = 20;
      Refine(refine, views, &X);  // Keeps X on failure.
    }
    errors = ReprojectionErrorsPx(views, X);
    const size_t worst = std::max_element(errors.begin(), errors.end()) - errors.begin();
    if (errors[worst] <= options.max_reprojection_error_px) break;
    views.erase(views.begin() + worst);
    ++result.num_dropped;
    if (views.size() < 2) {
      result.outcome = Outcome::kReprojection;
      return result;
    }
  }
  if (options.refine) {
    // The observations left are all within the threshold: least squares on
    // them is the maximum-likelihood point under Gaussian noise (the Huber
    // loss above, there to resist the observations now dropped, weighs
    // residuals beyond its scale linearly). Kept if every observation stays
    // within the threshold.
    RefineOptions refine;
    refine.loss = LossFunctionType::kTrivial;
    refine.max_num_iterations = 20;
    Eigen::Vector3d polished = X;
    if (Refine(refine, views, &polished)) {
      const std::vector<double> polished_errors = ReprojectionErrorsPx(views, polished);
      if (*std::max_element(polished_errors.begin(), polished_errors.end()) <= options.max_reprojection_error_px) {
        X = polished;
        errors = polished_errors;
      }
    }
  }
  std::vector<Eigen::Matrix3x4d> Ps;
  for (const View& v : views) Ps.push_back(v.P);
  if (!HasPositiveDepth(Ps, X)) {
    result.outcome = Outcome::kCheirality;
    return result;
  }
  double max_angle_deg = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    for (size_t j = i + 1; j < views.size(); ++j) {
      max_angle_deg = std::max(max_angle_deg, TriangulationAngleDeg(views[i].center, views[j].center, X));
    }
  }
  if (max_angle_deg < options.min_tri_angle_deg) {
    result.outcome = Outcome::kAngle;
    return result;
  }
  result.outcome = Outcome::kPoint;
  result.xyz = X;
  double sum = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    result.track.push_back(views[i].element);
    sum += errors[i];
  }
  result.mean_error_px = sum / views.size();
  return result;
}

}  // namespace

void TrackTriangulationOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("TrackTriangulationOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (!(min_tri_angle_deg >= 0 && min_tri_angle_deg < 180)) fail("min_tri_angle_deg must be in [0, 180)", min_tri_angle_deg);
  if (!(max_reprojection_error_px > 0) || !std::isfinite(max_reprojection_error_px))
    fail("max_reprojection_error_px must be > 0", max_reprojection_error_px);
  if (num_threads < 0) fail("num_threads must be >= 0 (0 = every core)", num_threads);
}

TrackTriangulationStats TriangulateTracks(const TrackTriangulationOptions& options,
                                          const std::vector<std::vector<TrackElement>>& tracks,
                                          Reconstruction* reconstruction) {
  options.Check();
  TrackTriangulationStats stats;
  stats.num_tracks = tracks.size();
  // Validate and gather views first (sequential, throws on bad input).
  std::vector<std::vector<View>> all_views(tracks.size());
  for (size_t t = 0; t < tracks.size(); ++t) {
    for (const TrackElement& element : tracks[t]) {
      const auto it = reconstruction->images.find(element.image_id);
      if (it == reconstruction->images.end()) {
        throw std::invalid_argument("TriangulateTracks: unknown image " + std::to_string(element.image_id));
      }
      const Image& image = it->second;
      if (element.point2D_idx >= image.points2D.size()) {
        throw std::invalid_argument("TriangulateTracks: image " + std::to_string(element.image_id) + " has no point2D " +
                                    std::to_string(element.point2D_idx));
      }
      if (image.points2D[element.point2D_idx].HasPoint3D()) {
        throw std::invalid_argument("TriangulateTracks: point2D " + std::to_string(element.point2D_idx) + " of image " +
                                    std::to_string(element.image_id) + " already has a point3D");
      }
      View view;
      view.camera = &reconstruction->cameras.at(image.camera_id);
      view.cam_from_world = image.cam_from_world;
      view.P = image.cam_from_world.ToMatrix();
      view.xy = image.points2D[element.point2D_idx].xy;
      const Eigen::Vector3d ray = view.camera->CamFromImg(view.xy);
      if (!(ray.z() > 0)) continue;  // Beyond 90 degrees: not on the normalized plane.
      view.normalized = ray.hnormalized();
      view.center = image.CenterInWorld();
      view.element = element;
      all_views[t].push_back(view);
    }
  }
  std::vector<TrackResult> results(tracks.size());
  ParallelFor(tracks.size(), options.num_threads, [&](size_t t) {
    if (all_views[t].size() < 2) {
      results[t].outcome = Outcome::kReprojection;
      return;
    }
    results[t] = TriangulateOne(options, all_views[t]);
  });

  double sum_error = 0;
  for (const TrackResult& r : results) {
    stats.num_dropped_observations += r.num_dropped;
    switch (r.outcome) {
      case Outcome::kFailed: ++stats.num_rejected_failed; break;
      case Outcome::kCheirality: ++stats.num_rejected_cheirality; break;
      case Outcome::kReprojection: ++stats.num_rejected_reprojection; break;
      case Outcome::kAngle: ++stats.num_rejected_angle; break;
      case Outcome::kPoint: {
        const point3D_t id = reconstruction->AddPoint3D(r.xyz, r.track);
        reconstruction->points3D[id].error = r.mean_error_px;
        ++stats.num_points;
        stats.num_observations += r.track.size();
        sum_error += r.mean_error_px * r.track.size();
        break;
      }
    }
  }
  stats.mean_reprojection_error_px = stats.num_observations > 0 ? sum_error / stats.num_observations : 0;
  return stats;
}

}  // namespace mvg
