#include "lib/scene/reconstruction.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace mvg {

size_t Image::NumPoints3D() const {
  return std::count_if(points2D.begin(), points2D.end(),
                       [](const Point2D& p) { return p.HasPoint3D(); });
}

point3D_t Reconstruction::AddPoint3D(const Eigen::Vector3d& xyz, std::vector<TrackElement> track,
                                     std::array<uint8_t, 3> color) {
  const point3D_t id = points3D.empty() ? 1 : points3D.rbegin()->first + 1;
  for (const TrackElement& element : track) {
    Image& image = images.at(element.image_id);
    if (element.point2D_idx >= image.points2D.size()) {
      throw std::out_of_range("point2D_idx " + std::to_string(element.point2D_idx) +
                              " out of range for image " + std::to_string(element.image_id));
    }
    image.points2D[element.point2D_idx].point3D_id = id;
  }
  Point3D& point = points3D[id];
  point.xyz = xyz;
  point.color = color;
  point.track = std::move(track);
  return id;
}

void Reconstruction::DeletePoint3D(point3D_t point3D_id) {
  auto it = points3D.find(point3D_id);
  if (it == points3D.end()) return;
  for (const TrackElement& element : it->second.track) {
    auto image = images.find(element.image_id);
    if (image != images.end() && element.point2D_idx < image->second.points2D.size()) {
      Point2D& point2D = image->second.points2D[element.point2D_idx];
      if (point2D.point3D_id == point3D_id) point2D.point3D_id = kInvalidPoint3DId;
    }
  }
  points3D.erase(it);
}

std::string Reconstruction::Validate() const {
  const std::vector<std::string> problems = Problems();
  return problems.empty() ? std::string() : problems.front();
}

std::vector<std::string> Reconstruction::Problems() const {
  std::vector<std::string> problems;
  auto add = [&](const std::string& s) {
    if (problems.size() < 1000) problems.push_back(s);
  };
  for (const auto& [camera_id, camera] : cameras) {
    if (camera.camera_id != camera_id) add("camera " + std::to_string(camera_id) + " has id mismatch");
    const std::string error = camera.Validate();
    if (!error.empty()) add("camera " + std::to_string(camera_id) + ": " + error);
  }
  // The names are built only for a problem found: this runs before every
  // bundle adjustment, over every observation of the model.
  for (const auto& [image_id, image] : images) {
    const auto name = [image_id = image_id, &image_name = image.name] {
      return "image " + std::to_string(image_id) + " (" + image_name + ")";
    };
    if (image.image_id != image_id) add(name() + " has id mismatch");
    if (!cameras.count(image.camera_id)) {
      add(name() + " refers to missing camera " + std::to_string(image.camera_id));
    }
    if (!image.cam_from_world.AllFinite()) add(name() + " has a non-finite cam_from_world");
    if (std::abs(image.cam_from_world.rotation.norm() - 1) > 1e-6) {
      add(name() + " has a non-unit quaternion");
    }
    for (size_t idx = 0; idx < image.points2D.size(); ++idx) {
      const Point2D& point2D = image.points2D[idx];
      if (!point2D.xy.allFinite()) add(name() + " point2D " + std::to_string(idx) + " is not finite");
      if (!point2D.HasPoint3D()) continue;
      if (!image.registered) {
        add(name() + " is not registered but its point2D " + std::to_string(idx) + " observes point3D " +
            std::to_string(point2D.point3D_id));
        continue;
      }
      auto point3D = points3D.find(point2D.point3D_id);
      if (point3D == points3D.end()) {
        add(name() + " point2D " + std::to_string(idx) + " refers to missing point3D " +
            std::to_string(point2D.point3D_id));
        continue;
      }
      const TrackElement element{image_id, static_cast<point2D_t>(idx)};
      const auto& track = point3D->second.track;
      if (std::find(track.begin(), track.end(), element) == track.end()) {
        add(name() + " point2D " + std::to_string(idx) + " refers to point3D " +
            std::to_string(point2D.point3D_id) + " whose track does not contain it");
      }
    }
  }
  const auto track_order = [](const TrackElement& a, const TrackElement& b) {
    return std::tie(a.image_id, a.point2D_idx) < std::tie(b.image_id, b.point2D_idx);
  };
  std::vector<TrackElement> sorted;  // One buffer for every track.
  for (const auto& [point3D_id, point3D] : points3D) {
    const auto name = [point3D_id = point3D_id] { return "point3D " + std::to_string(point3D_id); };
    if (!point3D.xyz.allFinite()) add(name() + " is not finite");
    if (point3D.track.empty()) add(name() + " has an empty track");
    sorted.assign(point3D.track.begin(), point3D.track.end());
    std::sort(sorted.begin(), sorted.end(), track_order);
    const bool duplicates = std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end();
    std::set<std::pair<image_t, point2D_t>> seen;  // Only with duplicates: each one after the first is named.
    for (const TrackElement& element : point3D.track) {
      const auto entry = [&] {
        return name() + " track entry (" + std::to_string(element.image_id) + ", " +
               std::to_string(element.point2D_idx) + ")";
      };
      if (duplicates && !seen.insert({element.image_id, element.point2D_idx}).second) {
        add(entry() + " is duplicated");
      }
      auto image = images.find(element.image_id);
      if (image == images.end()) {
        add(entry() + " refers to missing image");
        continue;
      }
      if (element.point2D_idx >= image->second.points2D.size()) {
        add(entry() + " refers to missing point2D (image has " +
            std::to_string(image->second.points2D.size()) + ")");
        continue;
      }
      const point3D_t linked = image->second.points2D[element.point2D_idx].point3D_id;
      if (linked != point3D_id) {
        add(entry() + " refers to a point2D linked to " +
            (linked == kInvalidPoint3DId ? std::string("no point3D") : std::to_string(linked)));
      }
    }
  }
  return problems;
}

double Reconstruction::ReprojectionErrorPx(const Point3D& point3D,
                                           const TrackElement& element) const {
  const Image& image = images.at(element.image_id);
  const Camera& camera = cameras.at(image.camera_id);
  const auto xy = camera.ImgFromCam(image.cam_from_world * point3D.xyz);
  if (!xy) return std::numeric_limits<double>::infinity();
  return (*xy - image.points2D.at(element.point2D_idx).xy).norm();
}

void Reconstruction::UpdatePointErrors() {
  for (auto& [id, point3D] : points3D) {
    // Observations behind their camera (possible in unoptimized problems)
    // have no reprojection error; the mean is over the others.
    double sum = 0;
    size_t count = 0;
    for (const TrackElement& element : point3D.track) {
      const double error = ReprojectionErrorPx(point3D, element);
      if (!std::isfinite(error)) continue;
      sum += error;
      ++count;
    }
    point3D.error = count == 0 ? -1 : sum / count;
  }
}

size_t Reconstruction::NumObservations() const {
  size_t n = 0;
  for (const auto& [id, point3D] : points3D) n += point3D.track.size();
  return n;
}

ReconstructionStats Reconstruction::ComputeStats() const {
  ReconstructionStats stats;
  stats.num_cameras = cameras.size();
  stats.num_images = images.size();
  stats.num_registered_images = NumRegisteredImages();
  stats.num_points3D = points3D.size();
  stats.num_observations = NumObservations();
  if (!points3D.empty()) {
    stats.mean_track_length = double(stats.num_observations) / points3D.size();
  }
  if (!images.empty()) {
    stats.mean_observations_per_image = double(stats.num_observations) / images.size();
  }
  std::vector<double> errors;
  errors.reserve(stats.num_observations);
  double stored_sum = 0;
  size_t stored_count = 0;
  for (const auto& [id, point3D] : points3D) {
    if (point3D.error >= 0) {
      stored_sum += point3D.error;
      ++stored_count;
    }
    for (const TrackElement& element : point3D.track) {
      if (!images.count(element.image_id)) continue;
      const Image& image = images.at(element.image_id);
      if (element.point2D_idx >= image.points2D.size() || !cameras.count(image.camera_id)) continue;
      const double error = ReprojectionErrorPx(point3D, element);
      if (std::isfinite(error)) {
        errors.push_back(error);
      } else {
        ++stats.num_observations_behind_camera;
      }
    }
  }
  if (!errors.empty()) {
    double sum = 0;
    for (double e : errors) sum += e;
    stats.mean_reprojection_error_px = sum / errors.size();
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    stats.median_reprojection_error_px = errors[errors.size() / 2];
  }
  if (stored_count) stats.mean_stored_error_px = stored_sum / stored_count;
  return stats;
}

namespace {
bool Near(double a, double b, double tolerance) {
  if (a == b) return true;  // Also equal infinities.
  if (tolerance == 0) return std::isnan(a) && std::isnan(b);
  return std::abs(a - b) <= tolerance * std::max(1.0, std::max(std::abs(a), std::abs(b)));
}
}  // namespace

bool ReconstructionsEqual(const Reconstruction& a, const Reconstruction& b, double tolerance,
                          std::vector<std::string>* differences) {
  const size_t before = differences->size();
  auto diff = [&](const std::string& what) {
    if (differences->size() - before < 20) differences->push_back(what);
  };
  if (a.cameras.size() != b.cameras.size()) diff("camera counts differ");
  if (a.images.size() != b.images.size()) diff("image counts differ");
  if (a.points3D.size() != b.points3D.size()) diff("point3D counts differ");
  for (const auto& [id, ca] : a.cameras) {
    auto it = b.cameras.find(id);
    if (it == b.cameras.end()) { diff("camera " + std::to_string(id) + " missing"); continue; }
    const Camera& cb = it->second;
    if (ca.model_id != cb.model_id || ca.width != cb.width || ca.height != cb.height ||
        ca.params.size() != cb.params.size()) {
      diff("camera " + std::to_string(id) + " differs");
      continue;
    }
    for (size_t i = 0; i < ca.params.size(); ++i) {
      if (!Near(ca.params[i], cb.params[i], tolerance)) {
        diff("camera " + std::to_string(id) + " param " + std::to_string(i) + " differs");
      }
    }
  }
  for (const auto& [id, ia] : a.images) {
    auto it = b.images.find(id);
    if (it == b.images.end()) { diff("image " + std::to_string(id) + " missing"); continue; }
    const Image& ib = it->second;
    if (ia.name != ib.name || ia.camera_id != ib.camera_id ||
        ia.points2D.size() != ib.points2D.size()) {
      diff("image " + std::to_string(id) + " differs in name, camera or point count");
      continue;
    }
    const auto& qa = ia.cam_from_world.rotation.coeffs();
    const auto& qb = ib.cam_from_world.rotation.coeffs();
    for (int k = 0; k < 4; ++k) {
      if (!Near(qa(k), qb(k), tolerance)) diff("image " + std::to_string(id) + " rotation differs");
    }
    for (int k = 0; k < 3; ++k) {
      if (!Near(ia.cam_from_world.translation(k), ib.cam_from_world.translation(k), tolerance)) {
        diff("image " + std::to_string(id) + " translation differs");
      }
    }
    for (size_t j = 0; j < ia.points2D.size(); ++j) {
      const Point2D& pa = ia.points2D[j];
      const Point2D& pb = ib.points2D[j];
      if (!Near(pa.xy.x(), pb.xy.x(), tolerance) || !Near(pa.xy.y(), pb.xy.y(), tolerance) ||
          pa.point3D_id != pb.point3D_id) {
        diff("image " + std::to_string(id) + " point2D " + std::to_string(j) + " differs");
      }
    }
  }
  for (const auto& [id, pa] : a.points3D) {
    auto it = b.points3D.find(id);
    if (it == b.points3D.end()) { diff("point3D " + std::to_string(id) + " missing"); continue; }
    const Point3D& pb = it->second;
    for (int k = 0; k < 3; ++k) {
      if (!Near(pa.xyz(k), pb.xyz(k), tolerance)) diff("point3D " + std::to_string(id) + " xyz differs");
    }
    if (pa.color != pb.color) diff("point3D " + std::to_string(id) + " color differs");
    if (!Near(pa.error, pb.error, tolerance)) diff("point3D " + std::to_string(id) + " error differs");
    if (!(pa.track == pb.track)) diff("point3D " + std::to_string(id) + " track differs");
  }
  return differences->size() == before;
}

size_t Reconstruction::NumRegisteredImages() const {
  return static_cast<size_t>(
      std::count_if(images.begin(), images.end(), [](const auto& entry) { return entry.second.registered; }));
}

const Reconstruction& Reconstruction::RegisteredOnly(Reconstruction* storage) const {
  if (NumRegisteredImages() == images.size()) return *this;
  *storage = *this;
  for (auto it = storage->images.begin(); it != storage->images.end();) {
    it = it->second.registered ? std::next(it) : storage->images.erase(it);
  }
  return *storage;
}

}  // namespace mvg
