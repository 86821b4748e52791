#include "synth/trajectory.h"

#include <algorithm>
#include <functional>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "synth/procedural.h"

namespace mvg::synth {
namespace {

// Two unit vectors spanning the plane orthogonal to up.
void PlaneAxes(const Eigen::Vector3d& up, Eigen::Vector3d* e1, Eigen::Vector3d* e2) {
  const Eigen::Vector3d u = up.normalized();
  Eigen::Vector3d a = std::abs(u.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  *e1 = (a - a.dot(u) * u).normalized();
  *e2 = u.cross(*e1);
}

Rigid3d RollAboutOpticalAxis(const Rigid3d& cam_from_world, double roll_rad) {
  const Eigen::Quaterniond roll(Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()));
  return Rigid3d(roll, Eigen::Vector3d::Zero()) * cam_from_world;
}

}  // namespace

Rigid3d LookAt(const Eigen::Vector3d& center_in_world, const Eigen::Vector3d& target_in_world,
               const Eigen::Vector3d& up_in_world) {
  const Eigen::Vector3d forward = target_in_world - center_in_world;
  if (!(forward.norm() > 0)) throw std::invalid_argument("LookAt: centre equals target");
  const Eigen::Vector3d z = forward.normalized();
  Eigen::Vector3d up = up_in_world.normalized();
  if (z.cross(up).norm() < 1e-6) up = std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = z.cross(up).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  const Eigen::Matrix3d cam_from_world = world_from_cam.transpose();
  return Rigid3d(Eigen::Quaterniond(cam_from_world).normalized(), -(cam_from_world * center_in_world));
}

namespace {

// Orbit view at azimuth az (radians) and elevation el (radians).
Rigid3d OrbitPose(const Scene& scene, double radius, double az, double el) {
  const ViewHint hint = scene.Hint();
  Eigen::Vector3d e1, e2;
  PlaneAxes(scene.up_in_world, &e1, &e2);
  const Eigen::Vector3d up = scene.up_in_world.normalized();
  const Eigen::Vector3d center =
      hint.center + radius * (std::cos(el) * (std::cos(az) * e1 + std::sin(az) * e2) + std::sin(el) * up);
  return LookAt(center, hint.center, up);
}

// Walk view at t in [0, 1], moved by side_offset (metres, along the walk's
// side) and up_offset (metres, along up).
Rigid3d ForwardPose(const Scene& scene, double t, double side_offset, double up_offset) {
  const ViewHint hint = scene.Hint();
  const Eigen::Vector3d up = scene.up_in_world.normalized();
  const Eigen::Vector3d path = hint.walk_end - hint.walk_start;
  const double length = path.norm();
  const Eigen::Vector3d dir = path / length;
  Eigen::Vector3d side = dir.cross(up);
  if (side.norm() < 1e-6) side = Eigen::Vector3d::UnitX();
  side.normalize();
  const Eigen::Vector3d center = hint.walk_start + t * path +
                                 (0.02 * length * std::sin(2 * M_PI * t) + side_offset) * side + up_offset * up;
  const double yaw = 6 * M_PI / 180 * std::sin(3 * M_PI * t);
  const Eigen::Vector3d look = std::cos(yaw) * dir + std::sin(yaw) * side;
  return LookAt(center, center + look, up);
}

Rigid3d RandomPose(const Scene& scene, SceneRng& rng) {
  const ViewHint hint = scene.Hint();
  Eigen::Vector3d e1, e2;
  PlaneAxes(scene.up_in_world, &e1, &e2);
  const Eigen::Vector3d up = scene.up_in_world.normalized();
  // Uniform in volume: r^3 uniform.
  const double r3 = rng.Uniform(std::pow(hint.shell_min, 3), std::pow(hint.shell_max, 3));
  const double r = std::cbrt(r3);
  const double az = rng.Uniform(0, 2 * M_PI);
  const double el = std::asin(rng.Uniform(std::sin(5 * M_PI / 180), std::sin(60 * M_PI / 180)));
  const Eigen::Vector3d center =
      hint.center + r * (std::cos(el) * (std::cos(az) * e1 + std::sin(az) * e2) + std::sin(el) * up);
  const double jitter_z = rng.Uniform(-1, 1), jitter_y = rng.Uniform(-1, 1), jitter_x = rng.Uniform(-1, 1);
  const Eigen::Vector3d jitter(jitter_x, jitter_y, jitter_z);
  const Eigen::Vector3d target = hint.center + 0.1 * hint.shell_min * jitter / std::sqrt(3.0);
  return RollAboutOpticalAxis(LookAt(center, target, up), rng.Uniform(-1, 1) * 10 * M_PI / 180);
}

constexpr uint64_t kRandomSeedSalt = 0x72616e646f6dull;

// The street loop of a scene: a rounded rectangle inside the bounds' extent in
// the plane orthogonal to up (axes e1, e2), `distance` in from its sides, with
// corner arcs of radius 2/3 distance; at the height of the hint's walk.
struct StreetLoop {
  Eigen::Vector3d e1, e2, up;
  double a0 = 0, a1 = 0, b0 = 0, b1 = 0;  // Arc centres' rectangle (e1, e2 coordinates).
  double radius = 0;                      // Corner arcs.
  double height = 0;                      // Along up.
  double Length() const { return 2 * (a1 - a0) + 2 * (b1 - b0) + 2 * M_PI * radius; }
};

std::optional<StreetLoop> MakeStreetLoop(const Scene& scene, double distance) {
  StreetLoop loop;
  PlaneAxes(scene.up_in_world, &loop.e1, &loop.e2);
  loop.up = scene.up_in_world.normalized();
  const Eigen::AlignedBox3d bounds = scene.Bounds();
  if (bounds.isEmpty()) return std::nullopt;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner = bounds.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
    const double v[3] = {corner.dot(loop.e1), corner.dot(loop.e2), corner.dot(loop.up)};
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], v[i]);
      hi[i] = std::max(hi[i], v[i]);
    }
  }
  if (distance <= 0) distance = 0.125 * std::min(hi[0] - lo[0], hi[1] - lo[1]);
  loop.radius = 2.0 / 3 * distance;
  const double inset = distance + loop.radius;
  loop.a0 = lo[0] + inset;
  loop.a1 = hi[0] - inset;
  loop.b0 = lo[1] + inset;
  loop.b1 = hi[1] - inset;
  if (!(loop.a1 >= loop.a0) || !(loop.b1 >= loop.b0)) return std::nullopt;
  // Above the walk by `distance`, looking down over what stands by the walls.
  loop.height = scene.Hint().walk_start.dot(loop.up) + distance;
  return loop;
}

// The street view at arc length u along the loop (counter-clockwise from the
// middle of the side at e2 = b0), `inward` metres further from the walls and
// `up_offset` higher, looking out of the loop along its normal, pitched down
// by 10 degrees.
Rigid3d StreetPose(const StreetLoop& loop, double u, double inward, double up_offset) {
  const double la = loop.a1 - loop.a0, lb = loop.b1 - loop.b0, quarter = 0.5 * M_PI * loop.radius;
  u = std::fmod(u, loop.Length());
  if (u < 0) u += loop.Length();
  // Segments in order: half side b0 (+e1), arc, side a1 (+e2), arc, side b1
  // (-e1), arc, side a0 (-e2), arc, half side b0.
  double a = 0, b = 0, normal_angle = 0;  // Outward normal angle in (e1, e2): -pi/2 at side b0.
  const double lengths[9] = {la / 2, quarter, lb, quarter, la, quarter, lb, quarter, la / 2};
  int segment = 0;
  while (segment < 8 && u > lengths[segment]) u -= lengths[segment++];
  const double mid_a = 0.5 * (loop.a0 + loop.a1);
  switch (segment) {
    case 0: a = mid_a + u, b = loop.b0, normal_angle = -M_PI / 2; break;
    case 1: a = loop.a1, b = loop.b0, normal_angle = -M_PI / 2 + u / loop.radius; break;
    case 2: a = loop.a1, b = loop.b0 + u, normal_angle = 0; break;
    case 3: a = loop.a1, b = loop.b1, normal_angle = u / loop.radius; break;
    case 4: a = loop.a1 - u, b = loop.b1, normal_angle = M_PI / 2; break;
    case 5: a = loop.a0, b = loop.b1, normal_angle = M_PI / 2 + u / loop.radius; break;
    case 6: a = loop.a0, b = loop.b1 - u, normal_angle = M_PI; break;
    case 7: a = loop.a0, b = loop.b0, normal_angle = M_PI + u / loop.radius; break;
    default: a = loop.a0 + u, b = loop.b0, normal_angle = -M_PI / 2; break;
  }
  const Eigen::Vector3d normal = std::cos(normal_angle) * loop.e1 + std::sin(normal_angle) * loop.e2;
  // On a side the arc centre is the foot of the normal: the point is radius out.
  const Eigen::Vector3d center = a * loop.e1 + b * loop.e2 + (loop.radius - inward) * normal +
                                 (loop.height + up_offset) * loop.up;
  const double pitch = 30 * M_PI / 180;
  const Eigen::Vector3d look = std::cos(pitch) * normal - std::sin(pitch) * loop.up;
  return LookAt(center, center + look, loop.up);
}


}  // namespace

std::vector<Rigid3d> OrbitTrajectory(const Scene& scene, int n, double elevation_deg, double radius) {
  if (radius <= 0) radius = scene.Hint().orbit_radius;
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) poses.push_back(OrbitPose(scene, radius, 2 * M_PI * k / n, elevation_deg * M_PI / 180));
  return poses;
}

std::vector<Rigid3d> ForwardTrajectory(const Scene& scene, int n) {
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) poses.push_back(ForwardPose(scene, n == 1 ? 0.0 : static_cast<double>(k) / (n - 1), 0, 0));
  return poses;
}

std::vector<Rigid3d> RandomTrajectory(const Scene& scene, int n, uint64_t seed) {
  SceneRng rng(seed ^ kRandomSeedSalt);
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) poses.push_back(RandomPose(scene, rng));
  return poses;
}

std::vector<Rigid3d> StreetTrajectory(const Scene& scene, int n, double distance) {
  const std::optional<StreetLoop> loop = MakeStreetLoop(scene, distance);
  if (!loop) throw std::invalid_argument("StreetTrajectory: the scene's bounds leave no loop " + std::to_string(distance) + " m inside them");
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) poses.push_back(StreetPose(*loop, loop->Length() * k / n, 0, 0));
  return poses;
}

ViewChecker::ViewChecker(const Scene& scene, const Camera& camera, const PlacementOptions& options)
    : caster_(scene), camera_(camera), options_(options) {
  if (options_.min_depth < 0) options_.min_depth = scene.Hint().min_depth;
  for (int j = 0; j < options_.grid_rows; ++j) {
    for (int i = 0; i < options_.grid_cols; ++i) {
      const Eigen::Vector2d xy((i + 0.5) * camera.width / options_.grid_cols, (j + 0.5) * camera.height / options_.grid_rows);
      const Eigen::Vector3d ray = camera.CamFromImg(xy);
      // Rays the renderer does not draw (behind, or folded back) count as misses.
      if (ray.allFinite() && ray.z() > 0) rays_in_cam_.push_back(ray / ray.z());
    }
  }
}

ViewFootprint ViewChecker::Footprint(const Rigid3d& cam_from_world) const {
  ViewFootprint footprint;
  const Eigen::Matrix3d world_from_cam = cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d center_in_world = cam_from_world.OriginOfBInA();
  int hits = 0, near = 0;
  for (const Eigen::Vector3d& ray_in_cam : rays_in_cam_) {
    const Eigen::Vector3d direction = world_from_cam * ray_in_cam;
    double z = 0;  // The ray's z is 1 in the camera, so its parameter is the depth.
    if (!caster_.Intersect(center_in_world, direction, &z)) continue;
    ++hits;
    if (z < options_.min_depth) ++near;
    footprint.points_in_world.push_back(center_in_world + z * direction);
  }
  const double total = std::max(1, options_.grid_cols * options_.grid_rows);
  footprint.hit_fraction = hits / total;
  footprint.near_fraction = near / total;
  return footprint;
}

double ViewChecker::SeenFraction(const ViewFootprint& footprint, const Rigid3d& cam_from_world) const {
  if (footprint.points_in_world.empty()) return 0;
  const Eigen::Matrix3d world_from_cam = cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d center_in_world = cam_from_world.OriginOfBInA();
  const double w = static_cast<double>(camera_.width), h = static_cast<double>(camera_.height);
  int seen = 0;
  for (const Eigen::Vector3d& point_in_world : footprint.points_in_world) {
    const Eigen::Vector3d point_in_cam = cam_from_world * point_in_world;
    if (!(point_in_cam.z() > 0)) continue;
    const std::optional<Eigen::Vector2d> xy = camera_.ImgFromCam(point_in_cam);
    if (!xy || xy->x() < 0 || xy->y() < 0 || xy->x() > w || xy->y() > h) continue;
    double z = 0;
    const Eigen::Vector3d direction = world_from_cam * (point_in_cam / point_in_cam.z());
    if (caster_.Intersect(center_in_world, direction, &z) && z >= point_in_cam.z() * (1 - 2e-3)) ++seen;
  }
  return static_cast<double>(seen) / footprint.points_in_world.size();
}

namespace {

std::string Percent(double fraction) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.0f%%", 100 * fraction);
  return buffer;
}

std::string Metres(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3g m", value);
  return buffer;
}

}  // namespace

std::optional<std::vector<Rigid3d>> PlaceTrajectory(const Scene& scene, const Camera& camera,
                                                    const TrajectoryRequest& request, std::string* error) {
  const ViewChecker checker(scene, camera, request.placement);
  const PlacementOptions& options = checker.options();
  const ViewHint hint = scene.Hint();
  const int n = request.views;
  std::vector<Rigid3d> poses;
  std::vector<ViewFootprint> footprints;
  const std::string what = "--trajectory " + request.type + ": ";
  const std::string clear_rule = "more than " + Percent(options.max_near_fraction) + " of the image nearer than " +
                                 Metres(options.min_depth);
  // Tries the candidates of view k in order; the first that is clear and
  // overlaps the views it must overlap is kept.
  const auto place = [&](int k, int num_candidates, const std::function<Rigid3d(int)>& candidate,
                         const std::function<bool(const ViewFootprint&, const Rigid3d&, double*)>& overlaps,
                         const std::string& hint_text) {
    double best_near = 1, best_overlap = 0;
    bool any_clear = false, any_hit = false;
    for (int c = 0; c < num_candidates; ++c) {
      const Rigid3d pose = candidate(c);
      ViewFootprint footprint = checker.Footprint(pose);
      if (!checker.Clear(footprint)) {
        if (footprint.hit_fraction > 0) {
          any_hit = true;
          best_near = std::min(best_near, footprint.near_fraction);
        }
        continue;
      }
      any_clear = true;
      double overlap = 1;
      if (!overlaps(footprint, pose, &overlap)) {
        best_overlap = std::max(best_overlap, overlap);
        continue;
      }
      poses.push_back(pose);
      footprints.push_back(std::move(footprint));
      return true;
    }
    const std::string view = "view " + std::to_string(k + 1) + " of " + std::to_string(n);
    if (!any_clear) {
      *error = what + view + " cannot be placed: every placement tried " +
               (any_hit ? "has " + clear_rule + " (best " + Percent(best_near) + ")" : "sees nothing of the scene or has " + clear_rule);
    } else {
      *error = what + view + " cannot be placed: the clear placements overlap the " +
               (request.type == "random" ? "earlier views" : "previous view") + " by at most " + Percent(best_overlap) +
               " (< --min-overlap " + Percent(options.min_overlap) + ")";
    }
    *error += "; " + hint_text;
    return false;
  };
  const auto overlaps_previous = [&](const ViewFootprint& footprint, const Rigid3d& pose, double* overlap) {
    if (poses.empty() || options.min_overlap <= 0) return true;
    *overlap = checker.Overlap(footprints.back(), poses.back(), footprint, pose);
    return *overlap >= options.min_overlap;
  };
  if (request.type == "orbit") {
    const double radius = request.radius > 0 ? request.radius : hint.orbit_radius;
    const double spacing = 2 * M_PI / n;
    const double max_shift = std::min(0.4 * spacing, 12 * M_PI / 180);
    const double elevation = request.elevation_deg * M_PI / 180;
    constexpr int kElevations = 5, kShifts = 5;
    const double shifts[kShifts] = {0, 0.5, -0.5, 1, -1};
    for (int k = 0; k < n; ++k) {
      const auto candidate = [&](int c) {
        const double el = std::min(elevation + (c / kShifts) * 5 * M_PI / 180, 85 * M_PI / 180);
        return OrbitPose(scene, radius, spacing * k + shifts[c % kShifts] * max_shift, el);
      };
      if (!place(k, kElevations * kShifts, candidate, overlaps_previous,
                 "try another --radius or --elevation, more --views, or a smaller --min-depth")) {
        return std::nullopt;
      }
    }
  } else if (request.type == "forward") {
    const double length = (hint.walk_end - hint.walk_start).norm();
    const double sides[5] = {0, 0.03, -0.03, 0.06, -0.06};
    for (int k = 0; k < n; ++k) {
      const double t = n == 1 ? 0.0 : static_cast<double>(k) / (n - 1);
      const auto candidate = [&](int c) { return ForwardPose(scene, t, sides[c % 5] * length, (c / 5) * 0.05 * length); };
      if (!place(k, 10, candidate, overlaps_previous, "use more --views or a smaller --min-depth")) return std::nullopt;
    }
  } else if (request.type == "street") {
    const std::optional<StreetLoop> loop = MakeStreetLoop(scene, request.street_distance);
    if (!loop) {
      *error = what + "the scene's bounds leave no loop " + Metres(request.street_distance) + " inside them; use a smaller --street-distance";
      return std::nullopt;
    }
    // Fractions of the corner radius away from the walls (negative: towards).
    constexpr int kInwards = 7, kHeights = 4, kShifts = 4;
    const double inwards[kInwards] = {0, 0.5, -0.25, 1, 1.5, 2, 2.5};
    const double shifts[kShifts] = {0, -0.25, 0.25, -0.5};  // Fractions of the spacing.
    const double spacing = loop->Length() / n;
    for (int k = 0; k < n; ++k) {
      // Then up by 0.5 to 1.5 radii, then along the loop by a quarter or half
      // of the spacing.
      const auto candidate = [&](int c) {
        const double u = spacing * (k + shifts[c / (kInwards * kHeights)]);
        return StreetPose(*loop, u, inwards[c % kInwards] * loop->radius,
                          ((c / kInwards) % kHeights) * 0.5 * loop->radius);
      };
      if (!place(k, kInwards * kHeights * kShifts, candidate, overlaps_previous, "use more --views, a larger --street-distance or a smaller --min-depth")) {
        return std::nullopt;
      }
    }
  } else if (request.type == "random") {
    SceneRng rng(request.seed ^ kRandomSeedSalt);
    const auto overlaps_some = [&](const ViewFootprint& footprint, const Rigid3d& pose, double* overlap) {
      if (poses.empty() || options.min_overlap <= 0) return true;
      *overlap = 0;
      for (size_t j = 0; j < poses.size(); ++j) {
        *overlap = std::max(*overlap, checker.Overlap(footprints[j], poses[j], footprint, pose));
        if (*overlap >= options.min_overlap) return true;
      }
      return false;
    };
    for (int k = 0; k < n; ++k) {
      if (!place(k, 200, [&](int) { return RandomPose(scene, rng); }, overlaps_some, "try a smaller --min-depth")) {
        return std::nullopt;
      }
    }
  } else {
    throw std::invalid_argument("PlaceTrajectory: unknown trajectory type '" + request.type + "'");
  }
  return poses;
}

bool CheckViewsClear(const ViewChecker& checker, const std::vector<Rigid3d>& cams_from_world, std::string* error) {
  for (size_t k = 0; k < cams_from_world.size(); ++k) {
    const ViewFootprint footprint = checker.Footprint(cams_from_world[k]);
    if (checker.Clear(footprint)) continue;
    *error = "view " + std::to_string(k + 1) + " of " + std::to_string(cams_from_world.size()) + " has " +
             (footprint.hit_fraction > 0 ? Percent(footprint.near_fraction) + " of the image nearer than " +
                                                Metres(checker.options().min_depth)
                                          : std::string("nothing of the scene in sight")) +
             " (at most " + Percent(checker.options().max_near_fraction) + " allowed)";
    return false;
  }
  return true;
}

std::optional<std::vector<Rigid3d>> ChessboardTrajectory(const Scene& scene, const Camera& camera,
                                                         int n, uint64_t seed, std::string* error) {
  if (!scene.target) {
    *error = "scene '" + scene.name + "' has no chessboard target";
    return std::nullopt;
  }
  const PlacedTarget& placed = *scene.target;
  const BoardSpec& board = placed.board;
  SceneRng rng(seed ^ 0x626f617264ull);
  const std::vector<Eigen::Vector3d> corners = board.CornerPoints();
  Eigen::Vector3d board_center(0.5 * (board.CornerCols() - 1) * board.Square(), 0.5 * (board.CornerRows() - 1) * board.Square(), 0);
  double extent = (board.CornerCols() + 1) * board.Square();
  // The direction the views come from (the boards' common front), the most
  // they tilt away from it, and how much of the image width the target fills.
  Eigen::Vector3d front = -Eigen::Vector3d::UnitZ(), up = -Eigen::Vector3d::UnitY();
  double max_tilt_deg = 50, min_fill = 0.25;
  if (board.NumFaces() > 1) {
    // Several boards facing one region (the cube's corner): from around the
    // mean of their fronts, tilted at most 20 degrees, so that every face is
    // seen at an angle, and large in the image, so that the oblique faces'
    // markers are still found.
    board_center = Eigen::Vector3d::Zero();
    front = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& corner : corners) board_center += corner / corners.size();
    for (int f = 0; f < board.NumFaces(); ++f) front -= board.TargetFromFace(f).rotation * Eigen::Vector3d::UnitZ();
    front.normalize();
    up = std::abs(front.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
    up = (up - up.dot(front) * front).normalized();
    extent = 0;
    for (const Eigen::Vector3d& corner : corners) extent = std::max(extent, 2 * (corner - board_center).norm());
    max_tilt_deg = 20;
    min_fill = 0.5;
  }
  const Eigen::Vector3d side_a = up.cross(front).normalized(), side_b = front.cross(side_a);
  const double width = static_cast<double>(camera.width), height = static_cast<double>(camera.height);
  std::vector<Rigid3d> poses;
  int attempts = 0;
  while (static_cast<int>(poses.size()) < n) {
    if (++attempts > 2000 * n + 10000) {
      *error = "found only " + std::to_string(poses.size()) + " of " + std::to_string(n) +
               " chessboard views that keep every corner inside a " + std::to_string(camera.width) + "x" +
               std::to_string(camera.height) + " " + camera.ModelName() + " image";
      return std::nullopt;
    }
    const double fill = rng.Uniform(min_fill, 0.8);
    const double distance = camera.FocalLengthX() * extent / (fill * width);
    const double tilt = rng.Uniform(0, max_tilt_deg) * M_PI / 180;
    const double azimuth = rng.Uniform(0, 2 * M_PI);
    Eigen::Vector3d center_in_target, target;
    if (board.NumFaces() == 1) {
      center_in_target = board_center + distance * Eigen::Vector3d(std::sin(tilt) * std::cos(azimuth),
                                                                   std::sin(tilt) * std::sin(azimuth), -std::cos(tilt));
      const double offset_y = rng.Uniform(-0.35, 0.35) * extent, offset_x = rng.Uniform(-0.35, 0.35) * extent;
      target = board_center + Eigen::Vector3d(offset_x, offset_y, 0);
    } else {
      center_in_target = board_center + distance * (std::sin(tilt) * (std::cos(azimuth) * side_a +
                                                                      std::sin(azimuth) * side_b) +
                                                    std::cos(tilt) * front);
      const double offset_a = rng.Uniform(-0.35, 0.35) * extent;
      target = board_center + offset_a * side_a + rng.Uniform(-0.35, 0.35) * extent * side_b;
    }
    const Rigid3d cam_from_target = RollAboutOpticalAxis(LookAt(center_in_target, target, up),
                                                         rng.Uniform(-30, 30) * M_PI / 180);
    // Every corner inside, with a margin of one projected square (and, for
    // several boards, every board seen from its front).
    bool ok = true;
    if (board.NumFaces() > 1) {
      for (int f = 0; f < board.NumFaces(); ++f) {
        const Rigid3d target_from_face = board.TargetFromFace(f);
        ok = ok && (center_in_target - target_from_face.translation).dot(target_from_face.rotation * Eigen::Vector3d::UnitZ()) < 0;
      }
    }
    const Eigen::Vector3d square_center = cam_from_target * board_center;
    const double margin = camera.FocalLengthX() * board.Square() / std::max(square_center.z(), 1e-9);
    for (const Eigen::Vector3d& corner : corners) {
      const Eigen::Vector3d p = cam_from_target * corner;
      const std::optional<Eigen::Vector2d> xy = camera.ImgFromCam(p);
      if (!(p.z() > 0) || !xy || xy->x() < margin || xy->y() < margin || xy->x() > width - margin ||
          xy->y() > height - margin) {
        ok = false;
        break;
      }
      // Inside the rendered field (see ViewRenderOptions::max_half_fov_deg)
      // and not folded back by a polynomial that turns around off-axis.
      const Eigen::Vector3d ray = camera.CamFromImg(*xy);
      if (std::abs(p.x()) > 3.7 * p.z() || std::abs(p.y()) > 3.7 * p.z() ||
          (ray.normalized() - p.normalized()).norm() > 1e-6) {
        ok = false;
        break;
      }
    }
    if (ok) poses.push_back(cam_from_target * placed.target_from_world);
  }
  return poses;
}

std::optional<std::vector<Rigid3d>> CoveringBoardTrajectory(const Scene& scene, const Camera& camera, int n,
                                                            uint64_t seed, int min_corners, std::string* error) {
  if (!scene.target) {
    *error = "scene '" + scene.name + "' has no board target";
    return std::nullopt;
  }
  const PlacedTarget& placed = *scene.target;
  const BoardSpec& board = placed.board;
  SceneRng rng(seed ^ 0x636f766572ull);
  const std::vector<Eigen::Vector3d> corners = board.CornerPoints();
  const double w = static_cast<double>(camera.width), h = static_cast<double>(camera.height);
  const Eigen::Vector2d anchors[8] = {{0, 0}, {w, 0}, {0, h}, {w, h}, {w / 2, 0}, {w / 2, h}, {0, h / 2}, {w, h / 2}};
  const double margin_px = 4, reach_px = 60;
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) {
    const int kind = k % 10;
    bool found = false;
    for (int attempt = 0; attempt < 20000 && !found; ++attempt) {
      Eigen::Vector2d anchor = kind < 8 ? anchors[kind] : Eigen::Vector2d::Zero();
      if (kind >= 8) {
        anchor.y() = rng.Uniform(0.15, 0.85) * h;
        anchor.x() = rng.Uniform(0.15, 0.85) * w;
      }
      const double on_board_y = rng.Uniform(1.5, board.CornerRows() - 2.5) * board.Square();
      const double on_board_x = rng.Uniform(1.5, board.CornerCols() - 2.5) * board.Square();
      const Eigen::Vector3d on_board(on_board_x, on_board_y, 0);
      const double distance = camera.FocalLengthX() * board.Square() / rng.Uniform(25, 55);
      const Eigen::Vector3d ray = camera.CamFromImg(anchor).normalized();
      const double tilt_axis = rng.Uniform(0, 2 * M_PI);
      const Eigen::Quaterniond facing = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray);
      const Eigen::Quaterniond tilt(Eigen::AngleAxisd(rng.Uniform(20, 60) * M_PI / 180,
                                                      Eigen::Vector3d(std::cos(tilt_axis), std::sin(tilt_axis), 0)));
      const Eigen::Quaterniond spin(Eigen::AngleAxisd(rng.Uniform(-0.6, 0.6), Eigen::Vector3d::UnitZ()));
      const Eigen::Quaterniond rotation = (facing * tilt * spin).normalized();
      const Rigid3d cam_from_target(rotation, distance * ray - rotation * on_board);
      const Eigen::Vector3d normal_in_cam = rotation * Eigen::Vector3d::UnitZ();
      // A point of the target seen inside the image (and the rendered field),
      // not edge-on and not folded back by the distortion polynomial.
      const auto seen = [&](const Eigen::Vector3d& point_in_target, Eigen::Vector2d* xy_out) {
        const Eigen::Vector3d p = cam_from_target * point_in_target;
        if (!(p.z() > 0) || std::abs(p.x()) > 3.7 * p.z() || std::abs(p.y()) > 3.7 * p.z()) return false;
        if (std::acos(std::clamp(p.normalized().dot(normal_in_cam), -1.0, 1.0)) > 70 * M_PI / 180) return false;
        const std::optional<Eigen::Vector2d> xy = camera.ImgFromCam(p);
        if (!xy || xy->x() < margin_px || xy->y() < margin_px || xy->x() > w - margin_px || xy->y() > h - margin_px) {
          return false;
        }
        if (xy_out) *xy_out = *xy;
        return (camera.CamFromImg(*xy).normalized() - p.normalized()).norm() <= 1e-6;
      };
      int visible = 0;
      double nearest = std::numeric_limits<double>::infinity();
      for (int j = 0; j < board.CornerRows(); ++j) {
        for (int i = 0; i < board.CornerCols(); ++i) {
          Eigen::Vector2d xy;
          if (!seen(corners[j * board.CornerCols() + i], &xy)) continue;
          // A ChArUco corner is found only with both markers beside it: the
          // two white squares among the four around it must be in view.
          bool detectable = true;
          for (int a = i; a <= i + 1 && detectable && board.IsCharuco(); ++a) {
            for (int b = j; b <= j + 1 && detectable; ++b) {
              if ((a + b) % 2 == 0) continue;  // Black square (a, b) spans [(a-1) s, a s] x [(b-1) s, b s].
              for (int da = -1; da <= 0 && detectable; ++da) {
                for (int db = -1; db <= 0 && detectable; ++db) {
                  detectable = seen(Eigen::Vector3d((a + da) * board.Square(), (b + db) * board.Square(), 0), nullptr);
                }
              }
            }
          }
          if (!detectable) continue;
          ++visible;
          nearest = std::min(nearest, (xy - anchor).norm());
        }
      }
      if (visible < min_corners || (kind < 8 && nearest > reach_px)) continue;
      poses.push_back(cam_from_target * placed.target_from_world);
      found = true;
    }
    if (!found) {
      *error = "found no board view for view " + std::to_string(k + 1) + " of a covering trajectory with " +
               std::to_string(min_corners) + " corners in a " + std::to_string(camera.width) + "x" +
               std::to_string(camera.height) + " " + camera.ModelName() + " image";
      return std::nullopt;
    }
  }
  return poses;
}

}  // namespace mvg::synth
