#include "lib/sfm/jobs.h"

#include "lib/util/thread_pool.h"

#include <algorithm>
#include <atomic>
#include <thread>

#include "lib/robust/estimators.h"
#include "lib/robust/sampler.h"
#include "lib/solvers/essential.h"

namespace mvg {
namespace {

std::vector<Eigen::Vector2d> Positions(const ImageKeypoints& image) {
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(image.keypoints.size());
  for (const Keypoint& kp : image.keypoints) xy.push_back(kp.xy);
  return xy;
}

uint64_t PairKey(uint32_t a, uint32_t b) { return (static_cast<uint64_t>(a) << 32) | b; }

}  // namespace

std::vector<TwoViewGeometry> VerifyPairs(const TwoViewGeometryOptions& options, int num_threads,
                                         const FeatureMatches& features,
                                         const std::map<camera_t, Camera>& cameras,
                                         std::vector<TwoViewStats>* stats, const ProgressCallback& progress) {
  options.Check();
  std::vector<TwoViewGeometry> geometries(features.pairs.size());
  std::vector<TwoViewStats> local(features.pairs.size());
  ParallelFor(
      features.pairs.size(), num_threads,
      [&](size_t p) {
        const ImagePairMatches& pair = features.pairs[p];
        const ImageKeypoints& image1 = features.images.at(pair.image_id1);
        const ImageKeypoints& image2 = features.images.at(pair.image_id2);
        const auto c1 = cameras.find(image1.camera_id), c2 = cameras.find(image2.camera_id);
        const bool calibrated = c1 != cameras.end() && c2 != cameras.end();
        TwoViewGeometryOptions pair_options = options;
        pair_options.ransac.random_seed = MixSeed(options.ransac.random_seed, PairKey(pair.image_id1, pair.image_id2));
        TwoViewGeometry geometry;
        if (!calibrated && (options.method == TwoViewMethod::kFivePoint || options.method == TwoViewMethod::kEightPoint)) {
          geometry.config = TwoViewConfig::kDegenerate;
        } else {
          geometry = EstimateTwoViewGeometry(pair_options, calibrated ? &c1->second : nullptr, Positions(image1),
                                             calibrated ? &c2->second : nullptr, Positions(image2), pair.matches,
                                             &local[p]);
        }
        geometry.image_id1 = pair.image_id1;
        geometry.image_id2 = pair.image_id2;
        geometries[p] = std::move(geometry);
      },
      progress);
  if (stats != nullptr) *stats = std::move(local);
  return geometries;
}

bool RegisterCorrespondences(const AbsolutePoseOptions& options, int num_threads,
                             const std::vector<ImageCorrespondences>& images,
                             const std::map<camera_t, Camera>& cameras, std::vector<ImagePose>* poses,
                             std::string* error, const ProgressCallback& progress) {
  options.Check();
  for (const ImageCorrespondences& image : images) {
    if (cameras.count(image.camera_id) == 0) {
      *error = "image " + image.name + " (id " + std::to_string(image.image_id) + ") has camera " +
               std::to_string(image.camera_id) + " which is not in the cameras";
      return false;
    }
  }
  std::vector<ImagePose> result(images.size());
  ParallelFor(
      images.size(), num_threads,
      [&](size_t i) {
        const ImageCorrespondences& image = images[i];
        const Camera& camera = cameras.at(image.camera_id);
        std::vector<Eigen::Vector2d> points2D;
        std::vector<Eigen::Vector3d> points3D;
        for (const Correspondence2D3D& c : image.correspondences) {
          points2D.push_back(c.xy);
          points3D.push_back(c.xyz);
        }
        AbsolutePoseOptions image_options = options;
        image_options.ransac.random_seed = MixSeed(options.ransac.random_seed, image.image_id);
        const AbsolutePoseResult r = EstimateAbsolutePose(image_options, camera, points2D, points3D);
        ImagePose& pose = result[i];
        pose.image_id = image.image_id;
        pose.camera_id = image.camera_id;
        pose.name = image.name;
        pose.num_correspondences = static_cast<uint32_t>(image.correspondences.size());
        pose.success = r.success;
        pose.camera = r.success ? r.camera : camera;
        if (r.success) {
          pose.cam_from_world = r.cam_from_world;
          for (size_t k = 0; k < r.inlier_mask.size(); ++k) {
            if (r.inlier_mask[k]) pose.inliers.push_back(static_cast<uint32_t>(k));
          }
        }
      },
      progress);
  *poses = std::move(result);
  return true;
}

ImageCorrespondences CorrespondencesToModel(const FeatureMatches& features, image_t image_id,
                                            const Reconstruction& reconstruction,
                                            const std::map<std::string, image_t>& model_image_by_name,
                                            std::vector<uint32_t>* keypoint_indices) {
  if (keypoint_indices != nullptr) keypoint_indices->clear();
  const ImageKeypoints& image = features.images.at(image_id);
  ImageCorrespondences out;
  out.image_id = image_id;
  out.camera_id = image.camera_id;
  out.name = image.name;
  std::vector<char> used(image.keypoints.size(), 0);
  for (const ImagePairMatches& pair : features.pairs) {
    const bool first = pair.image_id1 == image_id;
    if (!first && pair.image_id2 != image_id) continue;
    const ImageKeypoints& other = features.images.at(first ? pair.image_id2 : pair.image_id1);
    const auto model_id = model_image_by_name.find(other.name);
    if (model_id == model_image_by_name.end()) continue;
    const Image& model_image = reconstruction.images.at(model_id->second);
    for (const FeatureMatch& m : pair.matches) {
      const uint32_t mine = first ? m.point2D_idx1 : m.point2D_idx2;
      const uint32_t theirs = first ? m.point2D_idx2 : m.point2D_idx1;
      if (used[mine] || theirs >= model_image.points2D.size()) continue;
      const Point2D& observed = model_image.points2D[theirs];
      if (!observed.HasPoint3D()) continue;
      used[mine] = 1;
      Correspondence2D3D c;
      c.xy = image.keypoints[mine].xy;
      c.xyz = reconstruction.points3D.at(observed.point3D_id).xyz;
      c.point3D_id = static_cast<int64_t>(observed.point3D_id);
      out.correspondences.push_back(c);
      if (keypoint_indices != nullptr) keypoint_indices->push_back(mine);
    }
  }
  return out;
}

bool RegisterImagesIntoModel(const AbsolutePoseOptions& options, int num_threads,
                             const FeatureMatches& features, const std::map<camera_t, Camera>& cameras,
                             const std::set<std::string>& only_names, Reconstruction* reconstruction,
                             std::vector<ImagePose>* poses, std::string* error, const ProgressCallback& progress) {
  std::map<std::string, image_t> model_image_by_name;
  for (const auto& [id, image] : reconstruction->images) model_image_by_name[image.name] = id;
  std::vector<image_t> to_register;
  for (const auto& [id, image] : features.images) {
    const auto in_model = model_image_by_name.find(image.name);
    if (in_model != model_image_by_name.end()) {
      const Image& model_image = reconstruction->images.at(in_model->second);
      if (model_image.points2D.size() != image.keypoints.size()) {
        *error = "image " + image.name + " has " + std::to_string(model_image.points2D.size()) +
                 " points2D in the model but " + std::to_string(image.keypoints.size()) +
                 " keypoints in the matches file";
        return false;
      }
      continue;
    }
    if (!only_names.empty() && only_names.count(image.name) == 0) continue;
    if (reconstruction->cameras.count(image.camera_id) == 0 && cameras.count(image.camera_id) == 0) {
      *error = "image " + image.name + " has camera " + std::to_string(image.camera_id) +
               " which is in neither the model nor the cameras file";
      return false;
    }
    to_register.push_back(id);
  }
  std::vector<ImageCorrespondences> correspondences;
  std::vector<std::vector<uint32_t>> keypoint_indices(to_register.size());
  std::map<camera_t, Camera> all_cameras = cameras;
  for (const auto& [id, camera] : reconstruction->cameras) all_cameras[id] = camera;
  for (size_t i = 0; i < to_register.size(); ++i) {
    correspondences.push_back(
        CorrespondencesToModel(features, to_register[i], *reconstruction, model_image_by_name, &keypoint_indices[i]));
  }
  if (!RegisterCorrespondences(options, num_threads, correspondences, all_cameras, poses, error, progress)) {
    return false;
  }
  for (size_t i = 0; i < to_register.size(); ++i) {
    const ImagePose& pose = (*poses)[i];
    if (!pose.success) continue;
    const ImageKeypoints& keypoints = features.images.at(to_register[i]);
    if (reconstruction->cameras.count(keypoints.camera_id) == 0) {
      reconstruction->cameras[keypoints.camera_id] = all_cameras.at(keypoints.camera_id);
    }
    Image image;
    image.image_id = to_register[i];
    if (reconstruction->images.count(image.image_id) != 0) image.image_id = reconstruction->images.rbegin()->first + 1;
    image.name = keypoints.name;
    image.camera_id = keypoints.camera_id;
    image.cam_from_world = pose.cam_from_world;
    for (const Keypoint& kp : keypoints.keypoints) {
      Point2D p;
      p.xy = kp.xy;
      image.points2D.push_back(p);
    }
    const image_t new_id = image.image_id;
    reconstruction->images[new_id] = std::move(image);
    Image& added = reconstruction->images[new_id];
    // Link each inlier keypoint to its point3D (once per point).
    std::set<point3D_t> linked;
    for (uint32_t inlier : pose.inliers) {
      const Correspondence2D3D& c = correspondences[i].correspondences[inlier];
      const point3D_t point3D_id = static_cast<point3D_t>(c.point3D_id);
      if (!linked.insert(point3D_id).second) continue;
      const uint32_t k = keypoint_indices[i][inlier];
      added.points2D[k].point3D_id = point3D_id;
      reconstruction->points3D.at(point3D_id).track.push_back({new_id, k});
    }
  }
  return true;
}

void TriangulateJobOptions::Check() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("TriangulateJobOptions: " + what + " (got " + std::to_string(value) + ")");
  };
  if (!(max_epipolar_error_px > 0) || !std::isfinite(max_epipolar_error_px))
    fail("max_epipolar_error_px must be > 0", max_epipolar_error_px);
  if (tracks.min_track_length < 2) fail("min_track_length must be >= 2", static_cast<double>(tracks.min_track_length));
  triangulation.Check();
}

bool TriangulateModel(const TriangulateJobOptions& options, const FeatureMatches& features,
                      const std::vector<TwoViewGeometry>* geometries, Reconstruction* reconstruction,
                      TriangulateJobStats* stats, std::string* error) {
  options.Check();
  *stats = TriangulateJobStats();
  std::map<std::string, image_t> model_image_by_name;
  for (const auto& [id, image] : reconstruction->images) model_image_by_name[image.name] = id;
  std::map<image_t, image_t> model_id_of;  // features id -> model id
  for (const auto& [id, image] : features.images) {
    const auto it = model_image_by_name.find(image.name);
    if (it == model_image_by_name.end()) continue;
    Image& model_image = reconstruction->images.at(it->second);
    if (model_image.points2D.empty()) {
      for (const Keypoint& kp : image.keypoints) {
        Point2D p;
        p.xy = kp.xy;
        model_image.points2D.push_back(p);
      }
    } else if (model_image.points2D.size() != image.keypoints.size()) {
      *error = "image " + image.name + " has " + std::to_string(model_image.points2D.size()) +
               " points2D in the model but " + std::to_string(image.keypoints.size()) + " keypoints in the matches file";
      return false;
    }
    model_id_of[id] = it->second;
  }
  if (model_id_of.empty()) {
    *error = "no image of the matches file is in the model (images are matched by name)";
    return false;
  }
  if (options.clear_points) {
    std::vector<point3D_t> existing;
    for (const auto& [id, point] : reconstruction->points3D) existing.push_back(id);
    for (point3D_t id : existing) reconstruction->DeletePoint3D(id);
  }
  stats->num_existing_points = reconstruction->points3D.size();

  std::vector<ImagePairMatches> pairs;
  std::vector<std::vector<double>> costs;
  if (geometries != nullptr) {
    for (const TwoViewGeometry& g : *geometries) {
      for (image_t id : {g.image_id1, g.image_id2}) {
        if (!features.images.count(id)) {
          *error = "geometry of pair (" + std::to_string(g.image_id1) + ", " + std::to_string(g.image_id2) +
                   ") names image " + std::to_string(id) + ", which the matches file does not have";
          return false;
        }
      }
      const auto a = model_id_of.find(g.image_id1), b = model_id_of.find(g.image_id2);
      if (a == model_id_of.end() || b == model_id_of.end()) continue;
      const ImageKeypoints& k1 = features.images.at(g.image_id1);
      const ImageKeypoints& k2 = features.images.at(g.image_id2);
      for (const FeatureMatch& m : g.inlier_matches) {
        if (m.point2D_idx1 >= k1.keypoints.size() || m.point2D_idx2 >= k2.keypoints.size()) {
          *error = "geometry of pair (" + std::to_string(g.image_id1) + ", " + std::to_string(g.image_id2) +
                   ") has an inlier match out of range of the keypoints";
          return false;
        }
      }
      ++stats->num_pairs;
      stats->num_matches += g.inlier_matches.size();
      stats->num_kept_matches += g.inlier_matches.size();
      pairs.push_back({a->second, b->second, g.inlier_matches});
    }
  } else {
    for (const ImagePairMatches& pair : features.pairs) {
      const auto a = model_id_of.find(pair.image_id1), b = model_id_of.find(pair.image_id2);
      if (a == model_id_of.end() || b == model_id_of.end()) continue;
      const Image& image1 = reconstruction->images.at(a->second);
      const Image& image2 = reconstruction->images.at(b->second);
      const Camera& camera1 = reconstruction->cameras.at(image1.camera_id);
      const Camera& camera2 = reconstruction->cameras.at(image2.camera_id);
      const Rigid3d cam2_from_cam1 = image2.cam_from_world * image1.cam_from_world.Inverse();
      const Eigen::Matrix3d E = EssentialFromRelativePose(cam2_from_cam1);
      std::vector<Eigen::Vector3d> r1, r2;
      for (const FeatureMatch& m : pair.matches) {
        r1.push_back(camera1.CamFromImg(image1.points2D[m.point2D_idx1].xy));
        r2.push_back(camera2.CamFromImg(image2.points2D[m.point2D_idx2].xy));
      }
      std::vector<double> residuals;
      SampsonSquaredErrors(r1, r2, E, &residuals);
      const double threshold = 0.5 * (camera1.ImgToNormalizedThreshold(options.max_epipolar_error_px) +
                                       camera2.ImgToNormalizedThreshold(options.max_epipolar_error_px));
      ImagePairMatches kept{a->second, b->second, {}};
      std::vector<double> kept_costs;
      for (size_t k = 0; k < pair.matches.size(); ++k) {
        if (residuals[k] <= threshold * threshold) {
          kept.matches.push_back(pair.matches[k]);
          kept_costs.push_back(residuals[k]);
        }
      }
      costs.push_back(std::move(kept_costs));
      ++stats->num_pairs;
      stats->num_matches += pair.matches.size();
      stats->num_kept_matches += kept.matches.size();
      pairs.push_back(std::move(kept));
    }
  }
  const auto tracks = BuildTracks(options.tracks, pairs, &stats->tracks, geometries == nullptr ? &costs : nullptr);
  // Tracks that touch existing points3D continue them (COLMAP's point
  // triangulator keeps the model's points): each free observation of such a
  // track joins the touched point that reprojects closest to it, if within
  // max_reprojection_error_px and the point has no observation in that image
  // yet. The rest of the track is not triangulated anew.
  std::vector<std::vector<TrackElement>> fresh;
  const double max_error = options.triangulation.max_reprojection_error_px;
  for (const auto& track : tracks) {
    std::vector<point3D_t> touched;
    for (const TrackElement& e : track) {
      const point3D_t id = reconstruction->images.at(e.image_id).points2D.at(e.point2D_idx).point3D_id;
      if (id != kInvalidPoint3DId && std::find(touched.begin(), touched.end(), id) == touched.end()) {
        touched.push_back(id);
      }
    }
    if (touched.empty()) {
      fresh.push_back(track);
      continue;
    }
    for (const TrackElement& e : track) {
      Point2D& point2D = reconstruction->images.at(e.image_id).points2D.at(e.point2D_idx);
      if (point2D.HasPoint3D()) continue;
      point3D_t best = kInvalidPoint3DId;
      double best_error = max_error;
      for (point3D_t id : touched) {
        const Point3D& point = reconstruction->points3D.at(id);
        const bool seen = std::any_of(point.track.begin(), point.track.end(),
                                      [&](const TrackElement& t) { return t.image_id == e.image_id; });
        if (seen) continue;
        const double error = reconstruction->ReprojectionErrorPx(point, e);
        if (error <= best_error) {
          best_error = error;
          best = id;
        }
      }
      if (best == kInvalidPoint3DId) continue;
      reconstruction->points3D.at(best).track.push_back(e);
      point2D.point3D_id = best;
      ++stats->num_continued_observations;
    }
  }
  stats->triangulation = TriangulateTracks(options.triangulation, fresh, reconstruction);
  if (stats->num_continued_observations > 0) reconstruction->UpdatePointErrors();
  return true;
}

}  // namespace mvg
