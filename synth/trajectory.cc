#include "synth/trajectory.h"

#include <algorithm>
#include <cmath>
#include <limits>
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

std::vector<Rigid3d> OrbitTrajectory(const Scene& scene, int n, double elevation_deg, double radius) {
  const ViewHint hint = scene.Hint();
  if (radius <= 0) radius = hint.orbit_radius;
  Eigen::Vector3d e1, e2;
  PlaneAxes(scene.up_in_world, &e1, &e2);
  const Eigen::Vector3d up = scene.up_in_world.normalized();
  const double el = elevation_deg * M_PI / 180;
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    const Eigen::Vector3d center =
        hint.center + radius * (std::cos(el) * (std::cos(a) * e1 + std::sin(a) * e2) + std::sin(el) * up);
    poses.push_back(LookAt(center, hint.center, up));
  }
  return poses;
}

std::vector<Rigid3d> ForwardTrajectory(const Scene& scene, int n) {
  const ViewHint hint = scene.Hint();
  const Eigen::Vector3d up = scene.up_in_world.normalized();
  const Eigen::Vector3d path = hint.walk_end - hint.walk_start;
  const double length = path.norm();
  const Eigen::Vector3d dir = path / length;
  Eigen::Vector3d side = dir.cross(up);
  if (side.norm() < 1e-6) side = Eigen::Vector3d::UnitX();
  side.normalize();
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) {
    const double t = n == 1 ? 0.0 : static_cast<double>(k) / (n - 1);
    const Eigen::Vector3d center = hint.walk_start + t * path + 0.02 * length * std::sin(2 * M_PI * t) * side;
    const double yaw = 6 * M_PI / 180 * std::sin(3 * M_PI * t);
    const Eigen::Vector3d look = std::cos(yaw) * dir + std::sin(yaw) * side;
    poses.push_back(LookAt(center, center + look, up));
  }
  return poses;
}

std::vector<Rigid3d> RandomTrajectory(const Scene& scene, int n, uint64_t seed) {
  const ViewHint hint = scene.Hint();
  SceneRng rng(seed ^ 0x72616e646f6dull);
  Eigen::Vector3d e1, e2;
  PlaneAxes(scene.up_in_world, &e1, &e2);
  const Eigen::Vector3d up = scene.up_in_world.normalized();
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) {
    // Uniform in volume: r^3 uniform.
    const double r3 = rng.Uniform(std::pow(hint.shell_min, 3), std::pow(hint.shell_max, 3));
    const double r = std::cbrt(r3);
    const double az = rng.Uniform(0, 2 * M_PI);
    const double el = std::asin(rng.Uniform(std::sin(5 * M_PI / 180), std::sin(60 * M_PI / 180)));
    const Eigen::Vector3d center =
        hint.center + r * (std::cos(el) * (std::cos(az) * e1 + std::sin(az) * e2) + std::sin(el) * up);
    const Eigen::Vector3d jitter(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    const Eigen::Vector3d target = hint.center + 0.1 * hint.shell_min * jitter / std::sqrt(3.0);
    poses.push_back(RollAboutOpticalAxis(LookAt(center, target, up), rng.Uniform(-1, 1) * 10 * M_PI / 180));
  }
  return poses;
}

std::optional<std::vector<Rigid3d>> ChessboardTrajectory(const Scene& scene, const Camera& camera,
                                                         int n, uint64_t seed, std::string* error) {
  if (!scene.chessboard) {
    *error = "scene '" + scene.name + "' has no chessboard target";
    return std::nullopt;
  }
  const ChessboardTarget& board = *scene.chessboard;
  SceneRng rng(seed ^ 0x626f617264ull);
  const std::vector<Eigen::Vector3d> corners = board.CornersInTarget();
  Eigen::Vector3d board_center(0.5 * (board.cols - 1) * board.square, 0.5 * (board.rows - 1) * board.square, 0);
  double extent = (board.cols + 1) * board.square;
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
    for (const Rigid3d& target_from_face : board.target_from_faces) front -= target_from_face.rotation * Eigen::Vector3d::UnitZ();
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
      target = board_center + Eigen::Vector3d(rng.Uniform(-0.35, 0.35) * extent, rng.Uniform(-0.35, 0.35) * extent, 0);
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
    for (const Rigid3d& target_from_face : board.target_from_faces) {
      ok = ok && (center_in_target - target_from_face.translation).dot(target_from_face.rotation * Eigen::Vector3d::UnitZ()) < 0;
    }
    const Eigen::Vector3d square_center = cam_from_target * board_center;
    const double margin = camera.FocalLengthX() * board.square / std::max(square_center.z(), 1e-9);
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
    if (ok) poses.push_back(cam_from_target * board.target_from_world);
  }
  return poses;
}

std::optional<std::vector<Rigid3d>> CoveringBoardTrajectory(const Scene& scene, const Camera& camera, int n,
                                                            uint64_t seed, int min_corners, std::string* error) {
  if (!scene.chessboard) {
    *error = "scene '" + scene.name + "' has no board target";
    return std::nullopt;
  }
  const ChessboardTarget& board = *scene.chessboard;
  SceneRng rng(seed ^ 0x636f766572ull);
  const std::vector<Eigen::Vector3d> corners = board.CornersInTarget();
  const double w = static_cast<double>(camera.width), h = static_cast<double>(camera.height);
  const Eigen::Vector2d anchors[8] = {{0, 0}, {w, 0}, {0, h}, {w, h}, {w / 2, 0}, {w / 2, h}, {0, h / 2}, {w, h / 2}};
  const double margin_px = 4, reach_px = 60;
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) {
    const int kind = k % 10;
    bool found = false;
    for (int attempt = 0; attempt < 20000 && !found; ++attempt) {
      const Eigen::Vector2d anchor =
          kind < 8 ? anchors[kind] : Eigen::Vector2d(rng.Uniform(0.15, 0.85) * w, rng.Uniform(0.15, 0.85) * h);
      const Eigen::Vector3d on_board(rng.Uniform(1.5, board.cols - 2.5) * board.square,
                                     rng.Uniform(1.5, board.rows - 2.5) * board.square, 0);
      const double distance = camera.FocalLengthX() * board.square / rng.Uniform(25, 55);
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
      for (int j = 0; j < board.rows; ++j) {
        for (int i = 0; i < board.cols; ++i) {
          Eigen::Vector2d xy;
          if (!seen(corners[j * board.cols + i], &xy)) continue;
          // A ChArUco corner is found only with both markers beside it: the
          // two white squares among the four around it must be in view.
          bool detectable = true;
          for (int a = i; a <= i + 1 && detectable && board.IsCharuco(); ++a) {
            for (int b = j; b <= j + 1 && detectable; ++b) {
              if ((a + b) % 2 == 0) continue;  // Black square (a, b) spans [(a-1) s, a s] x [(b-1) s, b s].
              for (int da = -1; da <= 0 && detectable; ++da) {
                for (int db = -1; db <= 0 && detectable; ++db) {
                  detectable = seen(Eigen::Vector3d((a + da) * board.square, (b + db) * board.square, 0), nullptr);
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
      poses.push_back(cam_from_target * board.target_from_world);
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
