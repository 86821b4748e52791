// Camera trajectories around a Scene, all as cam_from_world.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"
#include "synth/scene.h"

namespace mvg::synth {

// The camera at center_in_world looking at target_in_world (its z axis),
// with its y axis (down in the image) as close to -up_in_world as possible.
// When the view direction is parallel to up, another up is chosen. Throws
// std::invalid_argument if center == target.
Rigid3d LookAt(const Eigen::Vector3d& center_in_world, const Eigen::Vector3d& target_in_world,
               const Eigen::Vector3d& up_in_world);

// n views evenly around the hint's centre at `radius` (<= 0: the hint's
// orbit_radius), raised by elevation_deg above the plane orthogonal to up,
// all looking at the centre. View k is at azimuth 360 k / n degrees.
std::vector<Rigid3d> OrbitTrajectory(const Scene& scene, int n, double elevation_deg, double radius);

// n views evenly along the hint's walk from walk_start to walk_end, each
// looking along the way, with a sideways sway of +-2% of the walk length and
// a yaw of +-6 degrees (sinusoids over the walk) so that the motion is not a
// pure forward translation.
std::vector<Rigid3d> ForwardTrajectory(const Scene& scene, int n);

// n views with centres uniform in the hint's shell [shell_min, shell_max]
// around its centre, 5 to 60 degrees above the plane orthogonal to up,
// looking at the centre moved by up to 10% of shell_min, rolled by up to
// +-10 degrees. Deterministic from seed.
std::vector<Rigid3d> RandomTrajectory(const Scene& scene, int n, uint64_t seed);

// For a chessboard scene: n random views (cam_from_world) that each see every
// inner corner inside the image with a margin of one projected square, from
// the board's front (z < 0 in the target frame), tilted up to 50 degrees
// and rolled up to 30 degrees, at distances where the board fills about 25 to
// 80% of the image width. nullopt (and `error`) when no such view is found.
std::optional<std::vector<Rigid3d>> ChessboardTrajectory(const Scene& scene, const Camera& camera,
                                                         int n, uint64_t seed, std::string* error);

}  // namespace mvg::synth
