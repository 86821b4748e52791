// Depth maps, pixel transfer, gt tracks and their file formats.
#include <gtest/gtest.h>

#include "lib/io/colmap_model.h"
#include "synth/dataset.h"
#include "synth/gltf_scene.h"
#include "synth/ground_truth.h"
#include "synth/procedural.h"
#include "synth/trajectory.h"
#include "tests/synth/synth_test_util.h"
#include "tests/test_util.h"

namespace mvg::synth {
namespace {

using mvg::test::MakeTempDir;
using mvg::test::TestRng;
using mvg::test::Uniform;
using synth::test::SharedGl;

TEST(DepthMapFile, RoundTripIsBitExact) {
  std::mt19937_64 rng = TestRng();
  DepthMap depth;
  depth.width = 37;
  depth.height = 23;
  for (int k = 0; k < depth.width * depth.height; ++k) {
    depth.z.push_back(k % 7 == 0 ? 0.f : static_cast<float>(Uniform(rng, 0.01, 1000)));
  }
  const std::string path = MakeTempDir() + "/a.depth";
  std::string error;
  ASSERT_TRUE(WriteDepthMap(path, depth, &error)) << error;
  const std::string bytes = mvg::test::ReadFile(path);
  EXPECT_EQ(bytes.substr(0, 8), "37&23&1&");
  EXPECT_EQ(bytes.size(), 8 + 37 * 23 * 4u);
  DepthMap read;
  ASSERT_TRUE(ReadDepthMap(path, &read, &error)) << error;
  EXPECT_EQ(read.width, 37);
  EXPECT_EQ(read.height, 23);
  EXPECT_EQ(read.z, depth.z);
  // Little-endian float32 after the header, row-major, top row first.
  float first;
  std::memcpy(&first, bytes.data() + 8 + 4, 4);
  EXPECT_EQ(first, depth.z[1]);
}

TEST(DepthMapFile, BadFilesNameTheProblem) {
  const std::string dir = MakeTempDir();
  std::string error;
  DepthMap depth;
  mvg::test::WriteFile(dir + "/a.depth", "hello");
  EXPECT_FALSE(ReadDepthMap(dir + "/a.depth", &depth, &error));
  EXPECT_NE(error.find("not a depth map"), std::string::npos) << error;
  mvg::test::WriteFile(dir + "/b.depth", std::string("2&2&1&") + std::string(12, '\0'));
  EXPECT_FALSE(ReadDepthMap(dir + "/b.depth", &depth, &error));
  EXPECT_NE(error.find("expected 16 bytes"), std::string::npos) << error;
  mvg::test::WriteFile(dir + "/c.depth", std::string("2&2&3&") + std::string(48, '\0'));
  EXPECT_FALSE(ReadDepthMap(dir + "/c.depth", &depth, &error));
  EXPECT_FALSE(ReadDepthMap(dir + "/missing.depth", &depth, &error));
}

TEST(InterpolateDepth, ExactOnAPlaneAndNoneAcrossSilhouettes) {
  // A plane z = 1 / (a x + b y + c) in a pinhole image has affine inverse depth.
  DepthMap depth;
  depth.width = 8;
  depth.height = 6;
  const auto z_at = [](double x, double y) { return 1.0 / (0.01 * x + 0.02 * y + 0.3); };
  for (int row = 0; row < 6; ++row) {
    for (int col = 0; col < 8; ++col) depth.z.push_back(static_cast<float>(z_at(col + 0.5, row + 0.5)));
  }
  const std::optional<double> z = InterpolateDepth(depth, Eigen::Vector2d(3.3, 2.9), 0.2);
  ASSERT_TRUE(z);
  EXPECT_NEAR(*z, z_at(3.3, 2.9), 1e-6 * *z);
  depth.z[2 * 8 + 3] = 0;  // A hole next to (3.3, 2.9).
  EXPECT_FALSE(InterpolateDepth(depth, Eigen::Vector2d(3.3, 2.9), 0.2));
  EXPECT_FALSE(InterpolateDepth(depth, Eigen::Vector2d(-1, 2), 0.2));
}

// The box of BoxTextured is the cube [-0.5, 0.5]^3: every unprojected pixel
// must lie on its surface, for a pinhole and a distorted camera.
TEST(DepthTruth, UnprojectionLandsOnTheMeshAndTransferIsConsistent) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(LoadGltfScene(mvg::test::DataPath("gltf/BoxTextured/BoxTextured.glb"), &scene, &error)) << error;
  const Eigen::AlignedBox3d box = scene.Bounds();
  ASSERT_NEAR(box.min().x(), -0.5, 1e-6);
  ASSERT_NEAR(box.max().z(), 0.5, 1e-6);
  GlRenderer& gl = SharedGl();
  ASSERT_TRUE(gl.Upload(scene, &error)) << error;
  const std::vector<Rigid3d> poses = OrbitTrajectory(scene, 6, 30, 2.5);
  for (const Camera& camera :
       {Camera::Create(1, CameraModelId::kPinhole, 320, 240, {300, 300, 160, 120}),
        Camera::Create(1, CameraModelId::kOpenCV, 320, 240, {280, 285, 158, 122, -0.2, 0.05, 0.001, -0.001})}) {
    ViewRenderOptions options;
    options.supersample = 2;
    ViewRenderer renderer(&gl, camera, options);
    std::vector<ViewTruth> views;
    for (const Rigid3d& cam_from_world : poses) {
      ViewTruth view;
      view.camera = camera;
      view.cam_from_world = cam_from_world;
      RgbImage image;
      double near_z, far_z;
      ClipPlanes(box, cam_from_world, &near_z, &far_z);
      ASSERT_TRUE(renderer.Render(cam_from_world, near_z, far_z, &image, &view.depth, &error)) << error;
      views.push_back(std::move(view));
    }
    std::mt19937_64 rng = TestRng();
    int on_surface = 0, transferred = 0, round_trips = 0;
    double max_surface_distance = 0, max_round_trip_px = 0;
    for (int trial = 0; trial < 3000; ++trial) {
      const size_t i = trial % views.size(), j = (i + 1) % views.size();
      const Eigen::Vector2d xy = mvg::test::UniformVector2(rng, {1, 1}, {319, 239});
      const std::optional<Eigen::Vector3d> point = UnprojectPixel(views[i], xy);
      if (!point) continue;
      ++on_surface;
      // Distance to the cube's surface: 0.5 - max |coordinate|.
      const double distance = std::abs(0.5 - point->cwiseAbs().maxCoeff());
      max_surface_distance = std::max(max_surface_distance, distance);
      const std::optional<TransferResult> to_j = TransferPixel(views[i], views[j], xy);
      ASSERT_TRUE(to_j);
      EXPECT_NEAR((*views[j].camera.ImgFromCam(views[j].cam_from_world * *point) - to_j->xy_in_j).norm(), 0, 1e-9);
      if (!to_j->visible_in_j) continue;
      ++transferred;
      const std::optional<TransferResult> back = TransferPixel(views[j], views[i], to_j->xy_in_j);
      if (!back) continue;  // j's depth there is at an edge.
      ++round_trips;
      max_round_trip_px = std::max(max_round_trip_px, (back->xy_in_j - xy).norm());
    }
    std::printf("%s: %d unprojected, max distance to the cube %.2e m; %d transferred, %d round trips, max %.2e px\n",
                camera.ModelName().c_str(), on_surface, max_surface_distance, transferred, round_trips,
                max_round_trip_px);
    EXPECT_GT(on_surface, 500);
    EXPECT_GT(round_trips, 200);
    EXPECT_LT(max_surface_distance, 2e-5);
    EXPECT_LT(max_round_trip_px, 0.01);
  }
}

// Render a small data set and check the gt model: consistent, zero
// reprojection error, observations inside the images, and points3D land on
// what is drawn (the colour at each observation matches the point's colour,
// unlike at a position shifted by a few pixels).
TEST(GroundTruthModel, TracksProjectOntoWhatIsDrawn) {
  const Scene scene = MakeCourtyardScene(1, {24, 6, 1024, 30000});
  const Camera camera = Camera::Create(1, CameraModelId::kSimpleRadial, 400, 300, {330, 200, 150, -0.05});
  std::map<camera_t, Camera> cameras = {{1, camera}};
  std::vector<ViewSpec> views;
  const std::vector<Rigid3d> poses = OrbitTrajectory(scene, 6, 20, 0);
  for (size_t k = 0; k < poses.size(); ++k) views.push_back({"v" + std::to_string(k) + ".png", 1, poses[k]});
  DatasetOptions options;
  options.render.supersample = 2;
  options.seed = 3;
  options.tracks.points_per_view = 300;
  const std::string dir = MakeTempDir();
  DatasetSummary summary;
  std::string error;
  ASSERT_TRUE(RenderDataset(scene, cameras, views, options, dir, &summary, &error)) << error;
  Reconstruction truth;
  ASSERT_TRUE(ReadColmapModel(dir + "/gt", &truth, &error)) << error;
  EXPECT_EQ(truth.Validate(), "");
  EXPECT_EQ(truth.images.size(), 6u);
  EXPECT_EQ(truth.points3D.size(), summary.num_points3D);
  EXPECT_GT(summary.num_points3D, 500u);
  const ReconstructionStats stats = truth.ComputeStats();
  EXPECT_LT(stats.mean_reprojection_error_px, 1e-9);
  EXPECT_GT(stats.mean_track_length, 2.0);
  std::map<image_t, RgbImage> images;
  for (const auto& [id, image] : truth.images) {
    ASSERT_TRUE(ReadPng(dir + "/images/" + image.name, &images[id], &error)) << error;
  }
  std::vector<int> at_truth, shifted;
  for (const auto& [point_id, point] : truth.points3D) {
    for (const TrackElement& element : point.track) {
      const Eigen::Vector2d xy = truth.images.at(element.image_id).points2D.at(element.point2D_idx).xy;
      ASSERT_GE(xy.x(), 0);
      ASSERT_LT(xy.x(), 400);
      ASSERT_GE(xy.y(), 0);
      ASSERT_LT(xy.y(), 300);
      const RgbImage& image = images.at(element.image_id);
      const auto& colour = point.color;  // a lambda may not capture a structured binding in C++17
      const auto colour_diff = [&](double x, double y) {
        const int col = std::clamp(static_cast<int>(x), 0, 399), row = std::clamp(static_cast<int>(y), 0, 299);
        int d = 0;
        for (int c = 0; c < 3; ++c) d += std::abs(int(image.rgb[(row * 400 + col) * 3 + c]) - int(colour[c]));
        return d;
      };
      at_truth.push_back(colour_diff(xy.x(), xy.y()));
      shifted.push_back(colour_diff(xy.x() + 6, xy.y() - 5));
    }
  }
  std::sort(at_truth.begin(), at_truth.end());
  std::sort(shifted.begin(), shifted.end());
  const int median_truth = at_truth[at_truth.size() / 2], median_shifted = shifted[shifted.size() / 2];
  std::printf("colour difference (sum over RGB) at the gt observations: median %d; 6 px away: median %d\n",
              median_truth, median_shifted);
  EXPECT_LT(median_truth, 40);
  EXPECT_GT(median_shifted, 3 * median_truth + 30);
}

TEST(CornerTruthFile, RoundTripIsExact) {
  std::mt19937_64 rng = TestRng();
  CornerTruth truth;
  truth.target.board.chessboard = ChessboardSpec{7, 5, 0.025};
  truth.target.target_from_world = mvg::test::RandomRigid3d(rng);
  for (int v = 0; v < 3; ++v) {
    CornerView view;
    view.image_id = v + 1;
    view.name = "00000" + std::to_string(v + 1) + ".png";
    view.cam_from_target = mvg::test::RandomRigid3d(rng);
    for (int k = 0; k < 35; k += 1 + v) view.corners.push_back({k, mvg::test::UniformVector2(rng, {0, 0}, {1280, 960})});
    truth.views.push_back(view);
  }
  const std::string path = MakeTempDir() + "/corners.txt";
  std::string error;
  ASSERT_TRUE(WriteCornerTruth(path, truth, "test", &error)) << error;
  CornerTruth read;
  ASSERT_TRUE(ReadCornerTruth(path, &read, &error)) << error;
  EXPECT_EQ(read.target.board.kind, BoardSpec::Kind::kChessboard);
  EXPECT_EQ(read.target.board.CornerCols(), 7);
  EXPECT_EQ(read.target.board.CornerRows(), 5);
  EXPECT_EQ(read.target.board.Square(), 0.025);
  ASSERT_EQ(read.views.size(), 3u);
  EXPECT_EQ(read.target.target_from_world.translation, truth.target.target_from_world.translation);
  for (int v = 0; v < 3; ++v) {
    EXPECT_EQ(read.views[v].name, truth.views[v].name);
    EXPECT_EQ(read.views[v].image_id, truth.views[v].image_id);
    EXPECT_EQ(read.views[v].cam_from_target.translation, truth.views[v].cam_from_target.translation);
    EXPECT_NEAR(read.views[v].cam_from_target.rotation.angularDistance(truth.views[v].cam_from_target.rotation), 0, 1e-15);
    ASSERT_EQ(read.views[v].corners.size(), truth.views[v].corners.size());
    for (size_t k = 0; k < read.views[v].corners.size(); ++k) {
      EXPECT_EQ(read.views[v].corners[k].corner_id, truth.views[v].corners[k].corner_id);
      EXPECT_EQ(read.views[v].corners[k].xy, truth.views[v].corners[k].xy);
    }
  }
  // Bad input names file and line.
  mvg::test::WriteFile(path, "BOARD 7 5 0.025\nTARGET_FROM_WORLD 1 0 0 0 0 0 0\nVIEW 1 a.png 1 0 0 0 0 0 1 1\n99 1 2\n");
  EXPECT_FALSE(ReadCornerTruth(path, &read, &error));
  EXPECT_NE(error.find(":4:"), std::string::npos) << error;
}

TEST(ProjectCorners, KeepsOnlyCornersInsideTheImage) {
  const Scene scene = MakeChessboardScene(5, 4, 0.1);
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 100, 100, {100, 100, 50, 50});
  // Corner (0, 0) straight ahead at 1 m: it is at the image centre; corners
  // with i >= 1 are at x >= 60, with i = 5.. out of the 100 px image.
  const Rigid3d cam_from_world(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 1));
  const CornerView view = ProjectCorners(*scene.target, camera, cam_from_world);
  for (const CornerObservation& corner : view.corners) {
    const int i = corner.corner_id % 5, j = corner.corner_id / 5;
    EXPECT_NEAR(corner.xy.x(), 50 + 100 * 0.1 * i, 1e-9);
    EXPECT_NEAR(corner.xy.y(), 50 + 100 * 0.1 * j, 1e-9);
  }
  EXPECT_EQ(view.corners.size(), 5u * 4u);  // x up to 90, y up to 80: all inside.
  const Rigid3d shifted(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.25, 0, 1));
  EXPECT_EQ(ProjectCorners(*scene.target, camera, shifted).corners.size(), 3u * 4u);  // x = 75 + 10 i < 100.
}

// The ChArUco cube's corners.txt: the FACE lines round-trip, ids run face
// after face, and a view lists only the faces it sees from the front.
TEST(CornerTruthFile, CharucoCubeFacesRoundTripAndOnlyFrontFacesAreListed) {
  const Scene scene = MakeCharucoCubeScene(8, 6, 0.04, 0.028, 6, "DICT_5X5_250", 16);
  ASSERT_TRUE(scene.target);
  const PlacedTarget& cube = *scene.target;
  ASSERT_EQ(cube.board.NumFaces(), 3);
  EXPECT_EQ(scene.Validate(), "");
  const std::vector<Eigen::Vector3d> corners = cube.board.CornerPoints();
  ASSERT_EQ(corners.size(), 105u);
  // Face f in the plane n_f = 0 (z, x, y), its board frame's z into the wall.
  for (int f = 0; f < 3; ++f) {
    for (int k = 0; k < 35; ++k) EXPECT_NEAR(corners[f * 35 + k][(f + 2) % 3], 0, 1e-15) << f << " " << k;
  }
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 1280, 960, {1000, 1000, 640, 480});
  std::string error;
  const auto poses = ChessboardTrajectory(scene, camera, 3, 1, &error);
  ASSERT_TRUE(poses) << error;
  CornerTruth truth;
  truth.target = cube;
  for (size_t v = 0; v < poses->size(); ++v) {
    CornerView view = ProjectCorners(cube, camera, (*poses)[v]);
    EXPECT_EQ(view.corners.size(), 105u) << v;  // Every corner of every face in view.
    view.image_id = v + 1;
    view.name = std::to_string(v) + ".png";
    truth.views.push_back(view);
  }
  // From behind face 0 (below the floor, looking up at it): none of face 0,
  // whose back is seen.
  const Eigen::Vector3d below(0.15, 0.15, -0.8);
  const Rigid3d cam_from_below = LookAt(below, Eigen::Vector3d(0.15, 0.15, 0), Eigen::Vector3d::UnitX());
  for (int k = 0; k < 35; ++k) {  // In front of the camera and inside the image, but seen from behind.
    const Eigen::Vector3d point_in_cam = cam_from_below * corners[k];
    ASSERT_GT(point_in_cam.z(), 0);
    const Eigen::Vector2d xy = *camera.ImgFromCam(point_in_cam);
    ASSERT_TRUE(xy.x() > 0 && xy.y() > 0 && xy.x() < 1280 && xy.y() < 960) << k;
  }
  for (const CornerObservation& corner : ProjectCorners(cube, camera, cam_from_below).corners) {
    EXPECT_GE(corner.corner_id, 35) << corner.corner_id;
  }
  const std::string path = MakeTempDir() + "/corners.txt";
  ASSERT_TRUE(WriteCornerTruth(path, truth, "test", &error)) << error;
  CornerTruth read;
  ASSERT_TRUE(ReadCornerTruth(path, &read, &error)) << error;
  EXPECT_EQ(read.target.board.kind, BoardSpec::Kind::kCharucoCube);
  EXPECT_EQ(read.target.board.charuco.dictionary_name, "DICT_5X5_250");
  EXPECT_EQ(read.target.board.charuco.squares_x, 8);
  EXPECT_EQ(read.target.board.charuco.marker, 0.028);
  ASSERT_EQ(read.views.size(), 3u);
  EXPECT_EQ(read.views[2].corners.back().corner_id, 104);
  // A FACE that is not the cube's is refused.
  std::string text = mvg::test::ReadFile(path);
  const size_t face = text.find("\nFACE ");
  ASSERT_NE(face, std::string::npos);
  text.replace(face + 1, text.find('\n', face + 1) - face - 1, "FACE 1 0 0 0 0 0 0");
  mvg::test::WriteFile(path, text);
  EXPECT_FALSE(ReadCornerTruth(path, &read, &error));
  EXPECT_NE(error.find("is not the ChArUco cube's face 0"), std::string::npos) << error;
}

}  // namespace
}  // namespace mvg::synth
