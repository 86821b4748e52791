#include "bench/bundle_problem.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "lib/geometry/rotation.h"

namespace mvg::bench {
namespace {

constexpr double kHeight = 2.0;

Eigen::Vector3d RandomDirection(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0, 1);
  Eigen::Vector3d v;
  do {
    // Never two draws in one call's arguments (their order is the
    // compiler's): drawn last coordinate first, as gcc evaluated them.
    const double z = normal(rng), y = normal(rng), x = normal(rng);
    v = Eigen::Vector3d(x, y, z);
  } while (v.norm() < 1e-6);
  return v.normalized();
}

Eigen::Quaterniond SmallRotation(std::mt19937_64& rng, double angle_deg) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle_deg * M_PI / 180, RandomDirection(rng)));
}

// Distortion of a plausible lens per model (zero beyond what the model has).
std::vector<double> ExtraParams(CameraModelId model_id) {
  switch (model_id) {
    case CameraModelId::kSimpleRadial: return {-0.05};
    case CameraModelId::kRadial: return {-0.05, 0.01};
    case CameraModelId::kOpenCV: return {-0.08, 0.01, 0.001, -0.0005};
    case CameraModelId::kOpenCVFisheye: return {0.05, -0.01, 0.002, -0.001};
    case CameraModelId::kFullOpenCV: return {-0.08, 0.01, 0.001, -0.0005, 0.001, 0, 0, 0};
    default: return {};
  }
}

Camera MakeCamera(camera_t camera_id, const BundleProblemOptions& options, double focal) {
  Camera camera = Camera::CreateDefault(camera_id, options.camera_model, focal, options.image_size, options.image_size);
  const std::vector<double> extra = ExtraParams(options.camera_model);
  const int first_extra = camera.NumFocalParams() + 2;
  for (size_t k = 0; k < extra.size() && first_extra + k < camera.params.size(); ++k) {
    camera.params[first_extra + k] = extra[k];
  }
  return camera;
}

// An image named PREFIX_NNNNN.png (zero-based) with the given orientation and centre.
void AddImage(image_t image_id, camera_t camera_id, const char* prefix, const Eigen::Matrix3d& world_from_cam,
              const Eigen::Vector3d& center_in_world, Reconstruction* truth) {
  Image image;
  image.image_id = image_id;
  image.camera_id = camera_id;
  char name[64];
  std::snprintf(name, sizeof(name), "%s_%05u.png", prefix, image_id - 1);
  image.name = name;
  image.cam_from_world =
      Rigid3d(Eigen::Matrix3d(world_from_cam.transpose()), -world_from_cam.transpose() * center_in_world);
  truth->images[image_id] = image;
}

// Adds the observations of `xyz` in every image it projects into (noisy),
// as a new point3D when it is seen at least twice.
void AddPoint(const BundleProblemOptions& options, const Eigen::Vector3d& xyz,
              const std::vector<image_t>& candidates, std::mt19937_64* rng, Reconstruction* truth) {
  std::normal_distribution<double> noise(0, options.noise_px);
  std::vector<std::pair<image_t, Eigen::Vector2d>> seen;
  for (const image_t image_id : candidates) {
    const Image& image = truth->images.at(image_id);
    const auto xy = truth->cameras.at(image.camera_id).ImgFromCam(image.cam_from_world * xyz);
    if (!xy || xy->x() < 0 || xy->y() < 0 || xy->x() > options.image_size || xy->y() > options.image_size) {
      continue;
    }
    seen.push_back({image.image_id, *xy});
  }
  std::sort(seen.begin(), seen.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  if (seen.size() < 2) return;
  Point3D point3D;
  point3D.xyz = xyz;
  const point3D_t point3D_id = truth->points3D.empty() ? 1 : truth->points3D.rbegin()->first + 1;
  for (const auto& [image_id, xy] : seen) {
    Image& image = truth->images.at(image_id);
    Point2D point2D;
    const double dy = noise(*rng), dx = noise(*rng);  // gcc's order, as in RandomDirection
    point2D.xy = xy + Eigen::Vector2d(dx, dy);
    point2D.point3D_id = point3D_id;
    point3D.track.push_back({image_id, static_cast<point2D_t>(image.points2D.size())});
    image.points2D.push_back(point2D);
  }
  truth->points3D[point3D_id] = std::move(point3D);
}

void MakeOrbit(const BundleProblemOptions& options, std::mt19937_64* rng, BundleProblem* problem) {
  constexpr double kRadius = 3, kBall = 1.5;
  Reconstruction& truth = problem->truth;
  // A field of view that holds the ball from the circle, with a margin.
  const double focal = 0.5 * options.image_size / (1.2 * kBall / (kRadius - kBall));
  std::vector<image_t> ids;
  for (int i = 0; i < options.num_images; ++i) {
    const image_t image_id = static_cast<image_t>(i + 1);
    const camera_t camera_id = options.shared_camera ? 1 : image_id;
    if (truth.cameras.count(camera_id) == 0) truth.cameras[camera_id] = MakeCamera(camera_id, options, focal);
    const double angle = 2 * M_PI * i / options.num_images;
    const Eigen::Vector3d center(kRadius * std::cos(angle), kRadius * std::sin(angle), i % 2 == 0 ? 1 : -1);
    // z towards the origin, x along the circle, y = z x x (down-ish).
    const Eigen::Vector3d z = -center.normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(z).normalized();
    Eigen::Matrix3d world_from_cam;
    world_from_cam << x, z.cross(x), z;
    world_from_cam = SmallRotation(*rng, options.tilt_deg).toRotationMatrix() * world_from_cam;
    AddImage(image_id, camera_id, "orbit", world_from_cam, center, &truth);
    ids.push_back(image_id);
  }
  std::uniform_real_distribution<double> uniform(-kBall, kBall);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (int n = 0; n < options.points_per_image; ++n) {
    Eigen::Vector3d xyz;
    do {
      const double z = uniform(*rng), y = uniform(*rng), x = uniform(*rng);  // gcc's order, as in RandomDirection
      xyz = Eigen::Vector3d(x, y, z);
    } while (xyz.norm() > kBall);
    AddPoint(options, xyz, ids, rng, &truth);
    lo = lo.cwiseMin(xyz);
    hi = hi.cwiseMax(xyz);
  }
  problem->extent = (hi - lo).norm();
}

}  // namespace

BundleProblem MakeBundleProblem(const BundleProblemOptions& options) {
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  BundleProblem problem;
  Reconstruction& truth = problem.truth;

  const int nx = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(options.num_images))));
  const int ny = (options.num_images + nx - 1) / nx;
  // A footprint of side sqrt(observations_per_point) grid cells at the
  // ground; the focal length that gives it at depth kHeight.
  const double footprint = std::sqrt(options.observations_per_point);
  const double tan_half_fov = footprint / (2 * kHeight);
  const double focal = 0.5 * options.image_size / tan_half_fov;

  if (options.orbit) {
    MakeOrbit(options, &rng, &problem);
    return problem;
  }
  const Eigen::Matrix3d world_from_cam_nadir = Eigen::Vector3d(1, -1, -1).asDiagonal();
  for (int i = 0; i < options.num_images; ++i) {
    const image_t image_id = static_cast<image_t>(i + 1);
    const camera_t camera_id = options.shared_camera ? 1 : image_id;
    if (truth.cameras.count(camera_id) == 0) truth.cameras[camera_id] = MakeCamera(camera_id, options, focal);
    const Eigen::Vector3d center(i % nx, i / nx, kHeight);
    const Eigen::Matrix3d world_from_cam = SmallRotation(rng, options.tilt_deg).toRotationMatrix() * world_from_cam_nadir;
    AddImage(image_id, camera_id, "gen", world_from_cam, center, &truth);
  }

  const double margin = 0.5 * footprint;
  const double x0 = -margin, x1 = nx - 1 + margin, y0 = -margin, y1 = ny - 1 + margin;
  const double density = options.points_per_image / (footprint * footprint);
  const size_t num_candidates = static_cast<size_t>(density * (x1 - x0) * (y1 - y0));
  const int reach = static_cast<int>(std::ceil(footprint)) + 1;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (size_t n = 0; n < num_candidates; ++n) {
    const double z = options.max_point_height * uniform(rng);  // gcc's order, as in RandomDirection
    const double y = y0 + (y1 - y0) * uniform(rng), x = x0 + (x1 - x0) * uniform(rng);
    const Eigen::Vector3d xyz(x, y, z);
    const int cx = static_cast<int>(std::lround(xyz.x())), cy = static_cast<int>(std::lround(xyz.y()));
    std::vector<image_t> candidates;
    for (int gy = std::max(0, cy - reach); gy <= std::min(ny - 1, cy + reach); ++gy) {
      for (int gx = std::max(0, cx - reach); gx <= std::min(nx - 1, cx + reach); ++gx) {
        if (gy * nx + gx < options.num_images) candidates.push_back(static_cast<image_t>(gy * nx + gx + 1));
      }
    }
    const size_t before = truth.points3D.size();
    AddPoint(options, xyz, candidates, &rng, &truth);
    if (truth.points3D.size() == before) continue;
    lo = lo.cwiseMin(xyz);
    hi = hi.cwiseMax(xyz);
  }
  problem.extent = truth.points3D.empty() ? 0 : (hi - lo).norm();
  return problem;
}

void PerturbBundleProblem(uint64_t seed, double extent, double rotation_deg, double center_fraction,
                          double point_fraction, double focal_fraction, Reconstruction* reconstruction) {
  std::mt19937_64 rng(seed);
  for (auto& [image_id, image] : reconstruction->images) {
    const Eigen::Quaterniond world_from_cam =
        SmallRotation(rng, rotation_deg) * image.cam_from_world.rotation.inverse();
    const Eigen::Vector3d center = image.CenterInWorld() + center_fraction * extent * RandomDirection(rng);
    image.cam_from_world = Rigid3d(world_from_cam.inverse().normalized(), -(world_from_cam.inverse() * center));
  }
  for (auto& [point3D_id, point3D] : reconstruction->points3D) {
    point3D.xyz += point_fraction * extent * RandomDirection(rng);
  }
  for (auto& [camera_id, camera] : reconstruction->cameras) {
    const int num_focal = camera.NumFocalParams();
    for (int k = 0; k < num_focal; ++k) camera.params[k] *= 1 + focal_fraction;
    for (size_t k = num_focal + 2; k < camera.params.size(); ++k) camera.params[k] = 0;
  }
}

std::vector<double> AlignedRotationErrorsDeg(const Reconstruction& truth, const Reconstruction& estimate) {
  Eigen::Matrix3Xd from(3, truth.points3D.size()), to(3, truth.points3D.size());
  int i = 0;
  for (const auto& [point3D_id, point3D] : truth.points3D) {
    from.col(i) = estimate.points3D.at(point3D_id).xyz;
    to.col(i) = point3D.xyz;
    ++i;
  }
  const Eigen::Matrix4d truth_from_estimate = Eigen::umeyama(from, to, true);
  const Eigen::Matrix3d sR = truth_from_estimate.topLeftCorner<3, 3>();
  const Eigen::Matrix3d R = sR / std::cbrt(sR.determinant());
  std::vector<double> errors;
  for (const auto& [image_id, image] : truth.images) {
    const Eigen::Matrix3d cam_from_truth_world =
        estimate.images.at(image_id).cam_from_world.rotation.toRotationMatrix() * R.transpose();
    errors.push_back(RotationErrorDeg(cam_from_truth_world, image.cam_from_world.rotation.toRotationMatrix()));
  }
  return errors;
}

}  // namespace mvg::bench
