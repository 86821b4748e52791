#include "lib/eval/keypoint_accuracy.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <unordered_map>

#include "lib/geometry/rotation.h"
#include "lib/solvers/triangulation.h"

namespace mvg {
namespace {

// Keypoint indices bucketed in square cells of `cell` px, for radius queries.
class KeypointGrid {
 public:
  KeypointGrid(const ImageKeypoints& keypoints, double cell) : keypoints_(keypoints), cell_(cell) {
    for (size_t i = 0; i < keypoints.keypoints.size(); ++i) cells_[Key(keypoints.keypoints[i].xy)].push_back(i);
  }
  // The nearest keypoint within max_distance (and passing `accept`), -1 if none.
  template <typename Accept>
  int Nearest(const Eigen::Vector2d& xy, double max_distance, Accept accept) const {
    const int64_t cx = Cell(xy.x()), cy = Cell(xy.y());
    const int64_t reach = static_cast<int64_t>(std::ceil(max_distance / cell_));
    int best = -1;
    double best_d2 = max_distance * max_distance;
    for (int64_t y = cy - reach; y <= cy + reach; ++y) {
      for (int64_t x = cx - reach; x <= cx + reach; ++x) {
        const auto it = cells_.find(Pack(x, y));
        if (it == cells_.end()) continue;
        for (size_t i : it->second) {
          const double d2 = (keypoints_.keypoints[i].xy - xy).squaredNorm();
          // Ties go to the smaller index, so the pairing is deterministic.
          if ((d2 < best_d2 || (d2 == best_d2 && best >= 0 && static_cast<int>(i) < best)) && accept(i)) {
            best_d2 = d2;
            best = static_cast<int>(i);
          }
        }
      }
    }
    return best;
  }

 private:
  int64_t Cell(double v) const { return static_cast<int64_t>(std::floor(v / cell_)); }
  // In unsigned arithmetic: a negative cell (a keypoint left of or above the
  // image) shifted as int64_t is undefined behaviour (UBSan found it).
  static int64_t Pack(int64_t x, int64_t y) {
    return static_cast<int64_t>((static_cast<uint64_t>(x) << 32) ^ (static_cast<uint64_t>(y) & 0xffffffffu));
  }
  int64_t Key(const Eigen::Vector2d& xy) const { return Pack(Cell(xy.x()), Cell(xy.y())); }
  const ImageKeypoints& keypoints_;
  double cell_;
  std::unordered_map<int64_t, std::vector<size_t>> cells_;
};

bool SameScale(double a, double b, double max_ratio) {
  return a > 0 && b > 0 && std::max(a, b) <= max_ratio * std::min(a, b);
}

}  // namespace

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  if (values.size() % 2 == 1) return values[mid];
  const double upper = values[mid];
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + mid));
}

int ScaleOctave(double scale) { return static_cast<int>(std::floor(std::log2(scale / 1.6))); }

std::vector<KeypointOffset> PairKeypoints(const ImageKeypoints& a, const ImageKeypoints& b, double max_distance_px,
                                          double max_scale_ratio) {
  std::vector<KeypointOffset> offsets;
  if (a.keypoints.empty() || b.keypoints.empty()) return offsets;
  const KeypointGrid grid_a(a, max_distance_px), grid_b(b, max_distance_px);
  for (size_t i = 0; i < a.keypoints.size(); ++i) {
    const Keypoint& ka = a.keypoints[i];
    const int j = grid_b.Nearest(ka.xy, max_distance_px,
                                 [&](size_t k) { return SameScale(ka.scale, b.keypoints[k].scale, max_scale_ratio); });
    if (j < 0) continue;
    const Keypoint& kb = b.keypoints[j];
    const int back = grid_a.Nearest(kb.xy, max_distance_px,
                                     [&](size_t k) { return SameScale(kb.scale, a.keypoints[k].scale, max_scale_ratio); });
    // Mutual, and the first of several keypoints at a's location (orientations).
    if (back < 0 || a.keypoints[back].xy != ka.xy || static_cast<size_t>(back) != i) continue;
    offsets.push_back({kb.xy.x() - ka.xy.x(), kb.xy.y() - ka.xy.y(), ka.scale, ka.xy.x(), ka.xy.y()});
  }
  return offsets;
}

OffsetSummary SummarizeOffsets(const std::vector<KeypointOffset>& offsets) {
  OffsetSummary summary;
  summary.count = offsets.size();
  if (offsets.empty()) return summary;
  std::vector<double> dx, dy;
  for (const KeypointOffset& o : offsets) {
    dx.push_back(o.dx);
    dy.push_back(o.dy);
    summary.mean_dx += o.dx;
    summary.mean_dy += o.dy;
  }
  summary.mean_dx /= offsets.size();
  summary.mean_dy /= offsets.size();
  for (const KeypointOffset& o : offsets) {
    summary.std_dx += (o.dx - summary.mean_dx) * (o.dx - summary.mean_dx);
    summary.std_dy += (o.dy - summary.mean_dy) * (o.dy - summary.mean_dy);
  }
  summary.std_dx = std::sqrt(summary.std_dx / offsets.size());
  summary.std_dy = std::sqrt(summary.std_dy / offsets.size());
  summary.median_dx = Median(dx);
  summary.median_dy = Median(dy);
  return summary;
}

ReprojectionSummary ReprojectReferenceTracks(const Reconstruction& reference,
                                             const std::map<std::string, const ImageKeypoints*>& keypoints_by_name,
                                             double max_distance_px) {
  std::map<image_t, std::unique_ptr<KeypointGrid>> grids;
  std::map<image_t, const ImageKeypoints*> sets;
  for (const auto& [image_id, image] : reference.images) {
    const auto it = keypoints_by_name.find(image.name);
    if (it == keypoints_by_name.end() || it->second == nullptr) continue;
    sets[image_id] = it->second;
    grids[image_id] = std::make_unique<KeypointGrid>(*it->second, max_distance_px);
  }
  ReprojectionSummary summary;
  std::vector<double> errors;
  for (const auto& [point3D_id, point3D] : reference.points3D) {
    std::vector<Eigen::Matrix3x4d> cams_from_world;
    std::vector<Eigen::Vector2d> normalized, pixels;
    std::vector<const Camera*> cameras;
    std::vector<const Image*> images;
    for (const TrackElement& element : point3D.track) {
      const auto grid = grids.find(element.image_id);
      if (grid == grids.end()) continue;
      const Image& image = reference.images.at(element.image_id);
      const Eigen::Vector2d& observed = image.points2D.at(element.point2D_idx).xy;
      const int k = grid->second->Nearest(observed, max_distance_px, [](size_t) { return true; });
      if (k < 0) continue;
      const Camera& camera = reference.cameras.at(image.camera_id);
      const Eigen::Vector2d xy = sets.at(element.image_id)->keypoints[k].xy;
      const Eigen::Vector3d ray = camera.CamFromImg(xy);
      cams_from_world.push_back(image.cam_from_world.ToMatrix());
      normalized.push_back(ray.hnormalized());
      pixels.push_back(xy);
      cameras.push_back(&camera);
      images.push_back(&image);
    }
    if (cams_from_world.size() < 2) continue;
    Eigen::Vector3d point3D_in_world;
    if (!TriangulateDlt(cams_from_world, normalized, &point3D_in_world)) continue;
    ++summary.tracks;
    for (size_t v = 0; v < images.size(); ++v) {
      const std::optional<Eigen::Vector2d> projected = cameras[v]->ImgFromCam(images[v]->cam_from_world * point3D_in_world);
      if (!projected) continue;
      errors.push_back((*projected - pixels[v]).norm());
    }
  }
  summary.observations = errors.size();
  if (errors.empty()) return summary;
  double sum = 0, sum2 = 0;
  for (double e : errors) {
    sum += e;
    sum2 += e * e;
  }
  summary.mean_px = sum / errors.size();
  summary.rms_px = std::sqrt(sum2 / errors.size());
  summary.median_px = Median(errors);
  return summary;
}

std::vector<double> ReferenceSampsonErrorsPx(const Reconstruction& reference, const FeatureMatches& features,
                                             const std::vector<TwoViewGeometry>& geometries) {
  std::map<std::string, const Image*> by_name;
  for (const auto& [image_id, image] : reference.images) by_name[image.name] = &image;
  std::vector<double> errors;
  for (const TwoViewGeometry& geometry : geometries) {
    const auto k1 = features.images.find(geometry.image_id1), k2 = features.images.find(geometry.image_id2);
    if (k1 == features.images.end() || k2 == features.images.end()) continue;
    const auto i1 = by_name.find(k1->second.name), i2 = by_name.find(k2->second.name);
    if (i1 == by_name.end() || i2 == by_name.end()) continue;
    const Image& image1 = *i1->second;
    const Image& image2 = *i2->second;
    const Camera& camera1 = reference.cameras.at(image1.camera_id);
    const Camera& camera2 = reference.cameras.at(image2.camera_id);
    const Rigid3d cam2_from_cam1 = image2.cam_from_world * image1.cam_from_world.Inverse();
    const Eigen::Matrix3d E =
        CrossMatrix(cam2_from_cam1.translation.normalized()) * cam2_from_cam1.rotation.toRotationMatrix();
    const double focal = 0.5 * (camera1.MeanFocalLength() + camera2.MeanFocalLength());
    for (const FeatureMatch& match : geometry.inlier_matches) {
      const Eigen::Vector3d x1 = camera1.CamFromImg(k1->second.keypoints.at(match.point2D_idx1).xy).hnormalized().homogeneous();
      const Eigen::Vector3d x2 = camera2.CamFromImg(k2->second.keypoints.at(match.point2D_idx2).xy).hnormalized().homogeneous();
      const Eigen::Vector3d Ex1 = E * x1, Etx2 = E.transpose() * x2;
      const double c = x2.dot(Ex1);
      const double denominator = Ex1.x() * Ex1.x() + Ex1.y() * Ex1.y() + Etx2.x() * Etx2.x() + Etx2.y() * Etx2.y();
      if (!(denominator > 0)) continue;
      errors.push_back(std::sqrt(c * c / denominator) * focal);
    }
  }
  return errors;
}

}  // namespace mvg
