// Trajectories keep every camera clear of the geometry and neighbouring views
// overlapping (synth/trajectory.h PlaceTrajectory), checked here on what the
// renderer itself draws: the exact depth maps of the placed views, not the
// ray caster that placed them.
#include <gtest/gtest.h>

#include <algorithm>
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
