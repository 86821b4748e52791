// Trajectories keep every camera clear of the geometry and neighbouring views
// overlapping (synth/trajectory.h PlaceTrajectory), checked here on what the
// renderer itself draws: the exact depth maps of the placed views, not the
// ray caster that placed them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "synth/dataset.h"
#include "lib/io/depth_map.h"
#include "synth/procedural.h"
#include "synth/ray_caster.h"
#include "synth/trajectory.h"
#include "synth/view_renderer.h"
#include "tests/synth/synth_test_util.h"
#include "tests/test_util.h"

namespace mvg::synth {
namespace {

using synth::test::SharedGl;

// The checker samples a 32 x 24 grid of rays; the rendered depth maps have
// every pixel, so their fractions may differ from the grid's by sampling.
constexpr double kNearSamplingSlack = 0.03;
constexpr double kOverlapSamplingSlack = 0.05;

// Fraction of the pixels of `depth` with a surface nearer than min_depth.
double NearFraction(const DepthMap& depth, double min_depth) {
  size_t near = 0;
  for (float z : depth.z) near += z > 0 && z < min_depth;
  return static_cast<double>(near) / depth.z.size();
}

// Fraction of view a's surface pixels (every 3rd row and column) that view b
// sees (TransferPixel: inside b and not occluded by b's depth map).
double SeenFraction(const ViewTruth& a, const ViewTruth& b) {
  int surface = 0, seen = 0;
  for (int row = 1; row < a.depth.height; row += 3) {
    for (int col = 1; col < a.depth.width; col += 3) {
      if (a.depth.z[static_cast<size_t>(row) * a.depth.width + col] <= 0) continue;
      ++surface;
      const auto transfer = TransferPixel(a, b, Eigen::Vector2d(col + 0.5, row + 0.5), 0.01);
      seen += transfer && transfer->visible_in_j;
    }
  }
  return surface > 0 ? static_cast<double>(seen) / surface : 0;
}

std::vector<ViewTruth> RenderTruth(const Scene& scene, const Camera& camera, const std::vector<Rigid3d>& poses) {
  GlRenderer& gl = SharedGl();
  std::string error;
  EXPECT_TRUE(gl.Upload(scene, &error)) << error;
  ViewRenderOptions options;
  ViewRenderer renderer(&gl, camera, options);
  std::vector<ViewTruth> views;
  for (const Rigid3d& cam_from_world : poses) {
    double near_z, far_z;
    ClipPlanes(scene.Bounds(), cam_from_world, &near_z, &far_z);
    RgbImage image;
    ViewTruth view{camera, cam_from_world, {}};
    EXPECT_TRUE(renderer.Render(cam_from_world, near_z, far_z, &image, &view.depth, &error)) << error;
    views.push_back(std::move(view));
  }
  return views;
}

TEST(RayCaster, AgreesWithTheRenderedExactDepth) {
  const Scene scene = MakeCourtyardScene(2, {24, 6, 256, 20000});
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 64, 48, {58, 58, 32, 24});
  const std::vector<Rigid3d> poses = OrbitTrajectory(scene, 3, 20, 0);
  const std::vector<ViewTruth> views = RenderTruth(scene, camera, poses);
  const RayCaster caster(scene);
  int compared = 0, agree = 0;
  for (const ViewTruth& view : views) {
    const Eigen::Matrix3d world_from_cam = view.cam_from_world.rotation.toRotationMatrix().transpose();
    for (int row = 0; row < 48; ++row) {
      for (int col = 0; col < 64; ++col) {
        const float z = view.depth.z[row * 64 + col];
        const Eigen::Vector3d ray = camera.CamFromImg(Eigen::Vector2d(col + 0.5, row + 0.5));
        double s = 0;
        const bool hit = caster.Intersect(view.cam_from_world.OriginOfBInA(), world_from_cam * (ray / ray.z()), &s);
        ++compared;
        agree += hit == (z > 0) && (!hit || std::abs(s - z) < 1e-4 * z);
      }
    }
  }
  // Pixels on silhouettes may see another triangle in each (a 1-pixel ring).
  EXPECT_GT(agree, 0.98 * compared) << agree << " of " << compared;
}

// Many seeds, every SfM trajectory: each placed view keeps 90% of its image
// farther than the minimum depth, and overlaps its neighbour by the minimum.
TEST(PlaceTrajectory, ViewsAreClearAndOverlapOnTheRenderedDepth) {
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 160, 120, {144, 144, 80, 60});
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const Scene scene = MakeCourtyardScene(seed, {24, 6, 256, 20000});
    for (const std::string type : {"orbit", "forward", "random"}) {
      TrajectoryRequest request;
      request.type = type;
      request.views = 8;
      request.seed = seed;
      std::string error;
      const auto poses = PlaceTrajectory(scene, camera, request, &error);
      ASSERT_TRUE(poses) << "seed " << seed << " " << type << ": " << error;
      ASSERT_EQ(poses->size(), 8u);
      const ViewChecker checker(scene, camera, request.placement);
      const double min_depth = checker.options().min_depth;
      const std::vector<ViewTruth> views = RenderTruth(scene, camera, *poses);
      double worst_near = 0, worst_overlap = 1;
      for (size_t k = 0; k < views.size(); ++k) {
        const double near = NearFraction(views[k].depth, min_depth);
        worst_near = std::max(worst_near, near);
        EXPECT_LE(near, request.placement.max_near_fraction + kNearSamplingSlack)
            << "seed " << seed << " " << type << " view " << k + 1;
        if (k == 0) continue;
        // Orbit and forward: the predecessor; random: the best earlier view.
        double overlap = 0;
        for (size_t j = (type == "random" ? 0 : k - 1); j < k; ++j) {
          overlap = std::max(overlap, std::min(SeenFraction(views[k], views[j]), SeenFraction(views[j], views[k])));
        }
        worst_overlap = std::min(worst_overlap, overlap);
        EXPECT_GE(overlap, request.placement.min_overlap - kOverlapSamplingSlack)
            << "seed " << seed << " " << type << " view " << k + 1;
      }
      std::printf("seed %d %-7s: worst near fraction %.3f (< %.2f m), worst neighbour overlap %.2f\n",
                  static_cast<int>(seed), type.c_str(), worst_near, min_depth, worst_overlap);
    }
  }
}

// The street loop: views 3 m (an eighth of the 24 m courtyard) from the walls
// on the straight parts, 3 m above the walk, each looking at its wall, evenly
// spaced along the loop.
TEST(StreetTrajectory, WalksAlongTheWallsLookingAtThem) {
  const Scene scene = MakeCourtyardScene(1, {24, 6, 256, 20000});
  const int n = 40;
  const std::vector<Rigid3d> poses = StreetTrajectory(scene, n, 0);
  ASSERT_EQ(poses.size(), static_cast<size_t>(n));
  int on_sides = 0;
  for (const Rigid3d& cam_from_world : poses) {
    const Eigen::Vector3d center = cam_from_world.OriginOfBInA();
    const Eigen::Vector3d look = cam_from_world.rotation.inverse() * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(center.y(), 1.6 + 3, 1e-9);
    EXPECT_NEAR(std::asin(-look.y()), 30 * M_PI / 180, 1e-9);  // Pitched down 30 degrees.
    const double wall_distance = 12 - std::max(std::abs(center.x()), std::abs(center.z()));
    EXPECT_GE(wall_distance, 3 - 1e-9);
    if (std::abs(std::abs(center.x()) - 9) < 1e-9 && std::abs(center.z()) < 7) {
      ++on_sides;
      EXPECT_NEAR(look.x() / std::hypot(look.x(), look.z()), center.x() > 0 ? 1 : -1, 1e-9);  // At its wall.
    }
  }
  EXPECT_GT(on_sides, n / 4);
  for (int k = 0; k + 1 < n; ++k) {
    const double step = (poses[k + 1].OriginOfBInA() - poses[k].OriginOfBInA()).norm();
    EXPECT_GT(step, 0.9 * (4 * 14 + 2 * M_PI * 2) / n);  // Chords of the corner arcs are a little shorter.
    EXPECT_LT(step, 1.0 * (4 * 14 + 2 * M_PI * 2) / n + 1e-9);
  }
}

// Placed street views are clear and overlap their predecessor on the rendered
// depth, and a view a quarter of the loop away sees nothing of them: each
// view overlaps only its neighbours (what retrieval with K neighbours needs).
// An object standing where the loop turns a corner can make a seed
// unplaceable (PlaceTrajectory says which view; another --street-distance
// may help): most seeds place.
TEST(PlaceTrajectory, StreetViewsOverlapOnlyTheirNeighbours) {
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 160, 120, {144, 144, 80, 60});
  int placed = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const Scene scene = MakeCourtyardScene(seed, {24, 6, 256, 20000});
    TrajectoryRequest request;
    request.type = "street";
    request.views = 100;
    std::string error;
    const auto poses = PlaceTrajectory(scene, camera, request, &error);
    if (!poses) {
      std::printf("seed %d street: %s\n", static_cast<int>(seed), error.c_str());
      EXPECT_NE(error.find("--trajectory street: view "), std::string::npos) << error;
      continue;
    }
    ++placed;
    const double min_depth = ViewChecker(scene, camera, request.placement).options().min_depth;
    const std::vector<ViewTruth> views = RenderTruth(scene, camera, *poses);
    double worst_overlap = 1, worst_far = 0;
    for (size_t k = 0; k < views.size(); ++k) {
      EXPECT_LE(NearFraction(views[k].depth, min_depth), request.placement.max_near_fraction + kNearSamplingSlack)
          << "seed " << seed << " view " << k + 1;
      if (k > 0) {
        const double overlap = std::min(SeenFraction(views[k], views[k - 1]), SeenFraction(views[k - 1], views[k]));
        worst_overlap = std::min(worst_overlap, overlap);
        EXPECT_GE(overlap, request.placement.min_overlap - kOverlapSamplingSlack) << "seed " << seed << " view " << k + 1;
      }
      const double far = SeenFraction(views[k], views[(k + views.size() / 4) % views.size()]);
      worst_far = std::max(worst_far, far);
      EXPECT_LT(far, 0.02) << "seed " << seed << " view " << k + 1;
    }
    std::printf("seed %d street: worst neighbour overlap %.2f, most seen a quarter loop away %.3f\n",
                static_cast<int>(seed), worst_overlap, worst_far);
  }
  EXPECT_GE(placed, 4);
}

// The facade (no objects, windows 2 cm off the walls) places every trajectory too.
TEST(PlaceTrajectory, FacadeViewsAreClear) {
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 160, 120, {144, 144, 80, 60});
  const Scene scene = MakeFacadeScene(2, {24, 6, 256, 20000});
  for (const std::string type : {"orbit", "forward", "random"}) {
    TrajectoryRequest request;
    request.type = type;
    request.views = 8;
    std::string error;
    const auto poses = PlaceTrajectory(scene, camera, request, &error);
    ASSERT_TRUE(poses) << type << ": " << error;
    for (const ViewTruth& view : RenderTruth(scene, camera, *poses)) {
      EXPECT_LE(NearFraction(view.depth, scene.Hint().min_depth), request.placement.max_near_fraction + kNearSamplingSlack);
    }
  }
}

// Board trajectories are placed by their corners; their views are clear of
// the board (2 squares) all the same, on the rendered depth.
TEST(PlaceTrajectory, BoardViewsAreClear) {
  const Camera camera = Camera::Create(1, CameraModelId::kOpenCV, 320, 240, {290, 290, 160, 120, -0.1, 0.01, 0, 0});
  const Scene scene = MakeCharucoScene(10, 7, 0.04, 0.028, 6, "DICT_5X5_250", 16);
  std::string error;
  const auto random = ChessboardTrajectory(scene, camera, 6, 3, &error);
  ASSERT_TRUE(random) << error;
  const auto cover = CoveringBoardTrajectory(scene, camera, 6, 3, 20, &error);
  ASSERT_TRUE(cover) << error;
  const ViewChecker checker(scene, camera, PlacementOptions());
  for (const auto* poses : {&*random, &*cover}) {
    EXPECT_TRUE(CheckViewsClear(checker, *poses, &error)) << error;
    for (const ViewTruth& view : RenderTruth(scene, camera, *poses)) {
      EXPECT_LE(NearFraction(view.depth, 2 * 0.04), PlacementOptions().max_near_fraction + kNearSamplingSlack);
    }
  }
}

TEST(PlaceTrajectory, SaysWhyWhenNoViewIsClear) {
  const Scene scene = MakeCourtyardScene(1, {24, 6, 256, 20000});
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 160, 120, {144, 144, 80, 60});
  TrajectoryRequest request;
  request.views = 4;
  request.placement.min_depth = 50;  // Farther than anything in the courtyard.
  std::string error;
  EXPECT_FALSE(PlaceTrajectory(scene, camera, request, &error));
  EXPECT_NE(error.find("view 1 of 4 cannot be placed"), std::string::npos) << error;
  EXPECT_NE(error.find("nearer than 50 m"), std::string::npos) << error;
  request.placement.min_depth = -1;
  request.views = 2;  // Opposite views.
  request.placement.min_overlap = 0.95;
  EXPECT_FALSE(PlaceTrajectory(scene, camera, request, &error));
  EXPECT_NE(error.find("view 2 of 2 cannot be placed: the clear placements overlap the previous view by at most"),
            std::string::npos) << error;
}

}  // namespace
}  // namespace mvg::synth
