// Camera trajectories around a Scene, all as cam_from_world.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/geometry/rigid3d.h"
#include "synth/ray_caster.h"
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

// n views along a closed loop `distance` metres (<= 0: an eighth of the
// smaller horizontal side of the scene's bounds) inside the bounds in the
// plane orthogonal to up, a rounded rectangle (corner arcs of 2/3 distance),
// at the height of the hint's walk, each looking out of the loop along its
// normal and pitched 10 degrees down: a walk along the facades of a street or
// the walls of a courtyard, so that each view overlaps only its neighbours
// along the loop (unlike orbit, forward and random views, which all look at
// one place). View k is at arc length L k / n from the middle of the side at
// the lowest e2 (PlaneAxes of up). Throws std::invalid_argument when the
// bounds are smaller than the loop needs.
std::vector<Rigid3d> StreetTrajectory(const Scene& scene, int n, double distance);

// For a chessboard scene: n random views (cam_from_world) that each see every
// inner corner inside the image with a margin of one projected square, from
// the board's front (z < 0 in the target frame), tilted up to 50 degrees
// and rolled up to 30 degrees, at distances where the board fills about 25 to
// 80% of the image width. For a target of several boards (the ChArUco cube)
// the views come from the mean of the boards' fronts, tilted up to 20
// degrees, in front of every board, filling 50 to 80% of the image width.
// nullopt (and `error`) when no such view is found.
std::optional<std::vector<Rigid3d>> ChessboardTrajectory(const Scene& scene, const Camera& camera,
                                                         int n, uint64_t seed, std::string* error);

// For a board scene (chessboard or ChArUco): n views of a partly visible
// board that together cover the whole image, corners and edges included, for
// calibrating wide lenses (ChArUco detection keeps partial boards; a
// chessboard detector needs the whole board, so this is for ChArUco). View k
// is anchored at an image corner (k % 10 < 4), an edge midpoint (k % 10 < 8)
// or a random pixel, puts a random board point at least 1.5 squares inside
// the board there, faces the camera along that ray tilted 20-60 degrees and
// spun up to +-35 degrees, at a distance where a square spans 25-55 pixels
// (at the focal length); it needs min_corners inner corners in the image (4
// px margin, not seen more edge-on than 70 degrees, within the rendered
// field; for ChArUco with both markers beside it in view, so that it can be
// detected) and, anchored, one within 60 px of its anchor. nullopt (and
// `error`) when no such view is found.
std::optional<std::vector<Rigid3d>> CoveringBoardTrajectory(const Scene& scene, const Camera& camera, int n,
                                                            uint64_t seed, int min_corners, std::string* error);

// What makes a view of a trajectory usable, checked by casting the rays of a
// grid_cols x grid_rows grid of pixel centres into the scene (RayCaster):
// - clear: at most max_near_fraction of the grid's rays meet a surface nearer
//   than min_depth (camera-frame z, metres), and at least one meets one;
// - overlapping: the overlap of two views is min(a's hits seen by b, b's hits
//   seen by a), "seen" = in front, inside the image and not occluded (the ray
//   from b's centre first meets the scene within 0.2% of the point's z).
struct PlacementOptions {
  double min_depth = -1;           // < 0: the scene hint's min_depth.
  double max_near_fraction = 0.1;
  double min_overlap = 0.3;        // Neighbouring views; 0: not checked.
  int grid_cols = 32;
  int grid_rows = 24;
};

// The rays of one view that meet the scene, and how near they are.
struct ViewFootprint {
  double near_fraction = 0;  // Grid rays meeting a surface nearer than min_depth / all grid rays.
  double hit_fraction = 0;   // Grid rays meeting a surface / all grid rays.
  std::vector<Eigen::Vector3d> points_in_world;  // Where the hitting rays meet the scene.
};

class ViewChecker {
 public:
  ViewChecker(const Scene& scene, const Camera& camera, const PlacementOptions& options);
  ViewFootprint Footprint(const Rigid3d& cam_from_world) const;
  bool Clear(const ViewFootprint& footprint) const {
    return footprint.hit_fraction > 0 && footprint.near_fraction <= options_.max_near_fraction;
  }
  // Fraction of `footprint`'s points that the view cam_from_world sees (0 if none).
  double SeenFraction(const ViewFootprint& footprint, const Rigid3d& cam_from_world) const;
  double Overlap(const ViewFootprint& a, const Rigid3d& a_from_world, const ViewFootprint& b,
                 const Rigid3d& b_from_world) const {
    return std::min(SeenFraction(a, b_from_world), SeenFraction(b, a_from_world));
  }
  const PlacementOptions& options() const { return options_; }  // min_depth resolved.
  const Camera& camera() const { return camera_; }

 private:
  RayCaster caster_;
  Camera camera_;
  PlacementOptions options_;
  std::vector<Eigen::Vector3d> rays_in_cam_;  // z = 1.
};

struct TrajectoryRequest {
  std::string type = "orbit";  // orbit, forward, random or street.
  int views = 20;
  double elevation_deg = 20;   // Orbit.
  double radius = 0;           // Orbit; <= 0: the scene's.
  uint64_t seed = 0;           // Random.
  double street_distance = 0;  // Street; <= 0: StreetTrajectory's default.
  PlacementOptions placement;
};

// The trajectory of OrbitTrajectory, ForwardTrajectory, RandomTrajectory or
// StreetTrajectory with every view clear and each view overlapping its
// predecessor (orbit, forward, street) or some earlier view (random) by
// placement.min_overlap. A view that is not is moved: an orbit view up by 5-20
// degrees of elevation and along the circle by up to 0.4 of the spacing (at
// most 12 degrees), a walk view sideways by up to 6% of the walk and up by 5%,
// a street view away from the walls by up to 2.5 corner radii (or 0.25 towards
// them), up by up to 1.5 radii and along the loop by up to half the
// spacing; random views are drawn again. nullopt
// and `error` (which view, what failed, the best value found) when no
// candidate works. Deterministic.
std::optional<std::vector<Rigid3d>> PlaceTrajectory(const Scene& scene, const Camera& camera,
                                                    const TrajectoryRequest& request, std::string* error);

// For poses made elsewhere (board trajectories, --poses): false and `error`
// naming the first view that is not clear.
bool CheckViewsClear(const ViewChecker& checker, const std::vector<Rigid3d>& cams_from_world, std::string* error);

}  // namespace mvg::synth
