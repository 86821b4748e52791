#include "tests/twoview/synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "lib/geometry/rotation.h"
#include "lib/io/colmap_model.h"
#include "lib/util/atomic_file.h"
#include "tests/test_util.h"

namespace mvg::synthetic {
namespace {

double U(std::mt19937_64& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

bool MakeDir(const std::string& dir) {
  return system(("mkdir -p '" + dir + "'").c_str()) == 0;
}

}  // namespace

namespace {

// The scene of `cameras` and `images` (poses set, points2D empty) looking at
// `points`, `visible[image_id]` listing the points each image sees: noisy
// keypoints of those plus 10% clutter, true tracks, matches with outliers and
// 2D-3D correspondences with outliers, all drawn from `rng`.
Scene Populate(const SceneOptions& options, const std::vector<Eigen::Vector3d>& points,
               std::map<camera_t, Camera> cameras, std::map<image_t, Image> images,
               const std::map<image_t, std::vector<int>>& visible, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0, options.noise_px);
  Scene scene;
  Reconstruction& truth = scene.truth;
  truth.cameras = std::move(cameras);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const Eigen::Vector3d& X : points) {
    lo = lo.cwiseMin(X);
    hi = hi.cwiseMax(X);
  }
  scene.extent = (hi - lo).norm();
  std::map<image_t, std::vector<int>> point_of_keypoint;  // -1 = clutter
  for (auto& [image_id, image] : images) {
    const Camera& camera = truth.cameras.at(image.camera_id);
    std::vector<int> owner = visible.at(image_id);
    const int clutter = static_cast<int>(owner.size() / 10);
    for (int c = 0; c < clutter; ++c) owner.push_back(-1);
    std::shuffle(owner.begin(), owner.end(), rng);
    for (int p : owner) {
      Point2D point2D;
      if (p >= 0) {
        point2D.xy = *camera.ImgFromCam(image.cam_from_world * points[p]) + test::DrawVector2(noise, rng);
      } else {
        point2D.xy = test::UniformVector2(rng, {0, 0}, {camera.width, camera.height});
      }
      image.points2D.push_back(point2D);
    }
    point_of_keypoint[image_id] = owner;
    truth.images[image_id] = image;
  }
  // True points with their tracks.
  std::map<int, std::vector<TrackElement>> tracks;
  for (const auto& [image_id, owner] : point_of_keypoint) {
    for (uint32_t k = 0; k < owner.size(); ++k) {
      if (owner[k] >= 0) tracks[owner[k]].push_back({image_id, k});
    }
  }
  std::map<int, point3D_t> point3D_of;
  for (const auto& [p, track] : tracks) {
    if (track.size() >= 2) point3D_of[p] = truth.AddPoint3D(points[p], track);
  }
  // Keypoints and matches.
  for (const auto& [image_id, image] : truth.images) {
    ImageKeypoints& kps = scene.features.images[image_id];
    kps.image_id = image_id;
    kps.camera_id = image.camera_id;
    kps.name = image.name;
    for (const Point2D& p : image.points2D) kps.keypoints.push_back({p.xy, 0, 0});
  }
  for (const auto& [id1, image1] : truth.images) {
    for (const auto& [id2, image2] : truth.images) {
      if (id2 <= id1) continue;
      std::map<int, uint32_t> in2;
      for (uint32_t k = 0; k < point_of_keypoint[id2].size(); ++k) {
        if (point_of_keypoint[id2][k] >= 0) in2[point_of_keypoint[id2][k]] = k;
      }
      ImagePairMatches pair{id1, id2, {}};
      for (uint32_t k = 0; k < point_of_keypoint[id1].size(); ++k) {
        const auto it = in2.find(point_of_keypoint[id1][k]);
        if (point_of_keypoint[id1][k] >= 0 && it != in2.end()) pair.matches.push_back({k, it->second});
      }
      if (static_cast<int>(pair.matches.size()) < options.min_common_points) continue;
      const size_t num_outliers = static_cast<size_t>(
          std::round(options.outlier_ratio / (1 - options.outlier_ratio) * pair.matches.size()));
      for (size_t o = 0; o < num_outliers; ++o) {
        pair.matches.push_back({static_cast<uint32_t>(rng() % image1.points2D.size()),
                                static_cast<uint32_t>(rng() % image2.points2D.size())});
      }
      std::shuffle(pair.matches.begin(), pair.matches.end(), rng);
      scene.features.pairs.push_back(std::move(pair));
    }
  }
  // 2D-3D correspondences with outliers.
  for (const auto& [image_id, image] : truth.images) {
    ImageCorrespondences corr;
    corr.image_id = image_id;
    corr.camera_id = image.camera_id;
    corr.name = image.name;
    for (uint32_t k = 0; k < image.points2D.size(); ++k) {
      const int p = point_of_keypoint[image_id][k];
      if (p < 0) continue;
      corr.correspondences.push_back({image.points2D[k].xy, points[p], static_cast<int64_t>(point3D_of.count(p) ? point3D_of[p] : -1)});
    }
    const size_t num_outliers = static_cast<size_t>(
        std::round(options.outlier_ratio / (1 - options.outlier_ratio) * corr.correspondences.size()));
    for (size_t o = 0; o < num_outliers; ++o) {
      const Camera& camera = truth.cameras.at(image.camera_id);
      corr.correspondences.push_back({test::UniformVector2(rng, {0, 0}, {camera.width, camera.height}),
                                      points[rng() % points.size()], -1});
    }
    std::shuffle(corr.correspondences.begin(), corr.correspondences.end(), rng);
    scene.correspondences.push_back(std::move(corr));
  }
  return scene;
}

}  // namespace

Scene MakeScene(const SceneOptions& options) {
  std::mt19937_64 rng(options.seed);
  std::map<camera_t, Camera> cameras;
  cameras[1] = Camera::Create(1, CameraModelId::kSimpleRadial, 1024, 768, {650, 512, 384, -0.03});
  const Camera& camera = cameras[1];
  // Points in an 8 x 4 x 8 box; cameras on a 120-degree arc of radius 9 around it.
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < options.num_points; ++i) points.push_back(test::UniformVector3(rng, {-4, -2, -4}, {4, 2, 4}));
  std::map<image_t, Image> images;
  std::map<image_t, std::vector<int>> visible;
  for (int v = 0; v < options.num_images; ++v) {
    Image image;
    image.image_id = v + 1;
    image.camera_id = 1;
    image.name = "view_" + std::to_string(v) + ".png";
    const double angle = DegToRad(-60 + 120.0 * v / std::max(1, options.num_images - 1));
    const Eigen::Vector3d center(9 * std::sin(angle), U(rng, -2, 2), -9 * std::cos(angle));
    const Eigen::Vector3d target = test::UniformVector3(rng, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5});
    const Eigen::Vector3d z = (target - center).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d world_from_cam;
    world_from_cam << x, y, z;
    const Eigen::Matrix3d roll = RotationFromAngleAxis(Eigen::Vector3d(0, 0, DegToRad(U(rng, -10, 10))));
    const Eigen::Matrix3d cam_from_world = roll * world_from_cam.transpose();
    image.cam_from_world = Rigid3d(cam_from_world, -(cam_from_world * center));
    std::vector<int>& owner = visible[image.image_id];
    for (int p = 0; p < options.num_points; ++p) {
      const Eigen::Vector3d in_cam = image.cam_from_world * points[p];
      const auto xy = camera.ImgFromCam(in_cam);
      if (!xy || xy->x() < 1 || xy->y() < 1 || xy->x() > 1023 || xy->y() > 767) continue;
      owner.push_back(p);
    }
    images[image.image_id] = image;
  }
  return Populate(options, points, cameras, images, visible, rng);
}

Scene SceneFromTruth(const Reconstruction& rendered, const SceneOptions& options) {
  std::mt19937_64 rng(options.seed);
  std::vector<Eigen::Vector3d> points;
  std::map<point3D_t, int> index;
  for (const auto& [id, point] : rendered.points3D) {
    index[id] = static_cast<int>(points.size());
    points.push_back(point.xyz);
  }
  std::map<image_t, Image> images;
  std::map<image_t, std::vector<int>> visible;
  for (const auto& [id, image] : rendered.images) {
    Image copy = image;
    copy.points2D.clear();
    std::vector<int>& owner = visible[id];
    for (const Point2D& p : image.points2D) {
      if (p.point3D_id != kInvalidPoint3DId) owner.push_back(index.at(p.point3D_id));
    }
    images[id] = copy;
  }
  return Populate(options, points, rendered.cameras, images, visible, rng);
}

bool WriteScene(const Scene& scene, const std::string& dir, std::string* error) {
  if (!MakeDir(dir + "/truth") || !MakeDir(dir + "/poses_only")) {
    *error = "cannot create folders in " + dir;
    return false;
  }
  const std::string comment = "synthetic scene with ground truth (tests/twoview/synthetic_scene.cc)";
  if (!WriteColmapCamerasText(scene.truth.cameras, dir + "/cameras.txt", error, comment)) return false;
  if (!WriteFeatureMatches(scene.features, dir + "/matches.txt", error, comment)) return false;
  if (!WriteFeatureMatches(scene.features, dir + "/matches.bin", error)) return false;
  if (!WriteCorrespondences(scene.correspondences, dir + "/correspondences.txt", error, comment)) return false;
  if (!WriteColmapModel(scene.truth, dir + "/truth", ModelFormat::kText, error, comment)) return false;
  Reconstruction poses_only;
  poses_only.cameras = scene.truth.cameras;
  for (const auto& [id, image] : scene.truth.images) {
    Image copy = image;
    copy.points2D.clear();
    poses_only.images[id] = copy;
  }
  if (!WriteColmapModel(poses_only, dir + "/poses_only", ModelFormat::kText, error, comment)) return false;
  return WriteFileAtomic(dir + "/extent.txt", std::to_string(scene.extent) + "\n", error);
}

ErrorStats Summarize(std::vector<double> values) {
  ErrorStats stats;
  stats.count = values.size();
  if (values.empty()) return stats;
  std::sort(values.begin(), values.end());
  stats.median = values[values.size() / 2];
  stats.p95 = values[std::min(values.size() - 1, static_cast<size_t>(0.95 * values.size()))];
  stats.max = values.back();
  return stats;
}

ErrorStats EvaluateGeometries(const Reconstruction& truth, const std::vector<TwoViewGeometry>& geometries,
                              size_t* num_without_pose) {
  std::vector<double> errors;
  *num_without_pose = 0;
  for (const TwoViewGeometry& g : geometries) {
    if (g.config != TwoViewConfig::kCalibrated && g.config != TwoViewConfig::kUncalibrated &&
        g.config != TwoViewConfig::kPlanar && g.config != TwoViewConfig::kPanoramic) {
      ++*num_without_pose;
      continue;
    }
    const Rigid3d& pose1 = truth.images.at(g.image_id1).cam_from_world;
    const Rigid3d& pose2 = truth.images.at(g.image_id2).cam_from_world;
    const Rigid3d cam2_from_cam1 = pose2 * pose1.Inverse();
    errors.push_back(RotationErrorDeg(g.cam2_from_cam1.rotation, cam2_from_cam1.rotation));
    if (getenv("TWOVIEW_SYNTH_VERBOSE")) {
      std::printf("pair %u %u: %s, %zu inliers, rotation error %.4f deg, baseline %.2f, view angle %.1f deg\n",
                  g.image_id1, g.image_id2, TwoViewConfigName(g.config), g.inlier_matches.size(), errors.back(),
                  (pose1.OriginOfBInA() - pose2.OriginOfBInA()).norm(),
                  RotationErrorDeg(pose1.rotation, pose2.rotation));
    }
  }
  return Summarize(errors);
}

ErrorStats EvaluatePoses(const Reconstruction& truth, const std::vector<ImagePose>& poses, size_t* num_failed) {
  std::map<std::string, const Image*> by_name;
  for (const auto& [id, image] : truth.images) by_name[image.name] = &image;
  std::vector<double> errors;
  *num_failed = 0;
  for (const ImagePose& pose : poses) {
    if (!pose.success) {
      ++*num_failed;
      continue;
    }
    errors.push_back(RotationErrorDeg(pose.cam_from_world.rotation, by_name.at(pose.name)->cam_from_world.rotation));
  }
  return Summarize(errors);
}

ErrorStats EvaluateModelPoses(const Reconstruction& truth, const Reconstruction& model) {
  std::map<std::string, const Image*> by_name;
  for (const auto& [id, image] : truth.images) by_name[image.name] = &image;
  std::vector<double> errors;
  for (const auto& [id, image] : model.images) {
    errors.push_back(RotationErrorDeg(image.cam_from_world.rotation, by_name.at(image.name)->cam_from_world.rotation));
  }
  return Summarize(errors);
}

ErrorStats EvaluatePoints(const Reconstruction& truth, double extent, const Reconstruction& model, size_t* num_wrong,
                          size_t min_track_length) {
  std::map<std::string, const Image*> by_name;
  for (const auto& [id, image] : truth.images) by_name[image.name] = &image;
  std::vector<double> errors;
  *num_wrong = 0;
  for (const auto& [id, point] : model.points3D) {
    if (point.track.size() < min_track_length) continue;
    std::map<point3D_t, int> votes;
    for (const TrackElement& e : point.track) {
      const Image* truth_image = by_name.at(model.images.at(e.image_id).name);
      const Point2D& p = truth_image->points2D.at(e.point2D_idx);
      votes[p.point3D_id]++;
    }
    const auto best = std::max_element(votes.begin(), votes.end(),
                                       [](const auto& a, const auto& b) { return a.second < b.second; });
    if (votes.size() > 1) ++*num_wrong;
    if (best->first == kInvalidPoint3DId) continue;
    errors.push_back((point.xyz - truth.points3D.at(best->first).xyz).norm() / extent);
    if (getenv("TWOVIEW_SYNTH_VERBOSE") && errors.back() > 0.0008) {
      std::printf("point %lu: error %.4f%% of extent, track length %zu (true track %zu), reprojection error %.2f px\n",
                  static_cast<unsigned long>(id), 100 * errors.back(), point.track.size(),
                  truth.points3D.at(best->first).track.size(), point.error);
    }
  }
  return Summarize(errors);
}

void RemoveImage(Reconstruction* reconstruction, const std::string& name) {
  image_t image_id = kInvalidImageId;
  for (const auto& [id, image] : reconstruction->images) {
    if (image.name == name) image_id = id;
  }
  if (image_id == kInvalidImageId) return;
  std::vector<point3D_t> to_delete;
  for (auto& [id, point] : reconstruction->points3D) {
    auto& track = point.track;
    track.erase(std::remove_if(track.begin(), track.end(), [&](const TrackElement& e) { return e.image_id == image_id; }),
                track.end());
    if (track.size() < 2) to_delete.push_back(id);
  }
  reconstruction->images.erase(image_id);
  for (point3D_t id : to_delete) reconstruction->DeletePoint3D(id);
}

}  // namespace mvg::synthetic
