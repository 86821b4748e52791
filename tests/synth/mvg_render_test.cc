// End-to-end tests of mvg-render: outputs, reproducibility, errors.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "lib/io/colmap_model.h"
#include "lib/io/depth_map.h"
#include "synth/ground_truth.h"
#include "tests/test_util.h"

namespace mvg {
namespace {

using test::DataPath;
using test::MakeTempDir;
using test::ReadFile;
using test::RunCommand;
using test::ToolPath;

std::string Render(const std::string& args) { return ToolPath("render") + " " + args; }

TEST(MvgRender, ChessboardDataSetHasEveryOutput) {
  const std::string out = MakeTempDir() + "/calib";
  const auto result = RunCommand(Render("--scene builtin:chessboard --board chessboard:7x5:0.03 --views 3 --image-size 640x480 "
                                        "--camera-model OPENCV --camera-params 500,500,320,240,-0.1,0.01,0,0 --seed 4 --out " + out));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.err.find("[3/3]"), std::string::npos) << result.err;
  for (const char* name : {"000001.png", "000002.png", "000003.png"}) {
    EXPECT_FALSE(ReadFile(out + "/images/" + name).empty()) << name;
    DepthMap depth;
    std::string error;
    EXPECT_TRUE(ReadDepthMap(out + "/depth/" + name + std::string(".depth"), &depth, &error)) << error;
    EXPECT_EQ(depth.width, 640);
  }
  Reconstruction gt;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(out + "/gt", &gt, &error)) << error;
  ASSERT_EQ(gt.cameras.size(), 1u);
  EXPECT_EQ(gt.cameras.begin()->second.ModelName(), "OPENCV");
  EXPECT_EQ(gt.cameras.begin()->second.params[4], -0.1);
  EXPECT_EQ(gt.images.size(), 3u);
  synth::CornerTruth corners;
  ASSERT_TRUE(synth::ReadCornerTruth(out + "/corners.txt", &corners, &error)) << error;
  EXPECT_EQ(corners.target.board.CornerCols(), 7);
  EXPECT_EQ(corners.target.board.CornerRows(), 5);
  EXPECT_EQ(corners.target.board.Square(), 0.03);
  ASSERT_EQ(corners.views.size(), 3u);
  for (const synth::CornerView& view : corners.views) {
    EXPECT_EQ(view.corners.size(), 35u);
    // cam_from_target equals the image's cam_from_world (target = world).
    const Image& image = gt.images.at(view.image_id);
    EXPECT_LT((image.cam_from_world.translation - view.cam_from_target.translation).norm(), 1e-12);
    // Corner truth is the projection through the distorted model.
    const Eigen::Vector3d corner(view.corners[3].corner_id % 7 * 0.03, view.corners[3].corner_id / 7 * 0.03, 0);
    const Camera& camera = gt.cameras.at(image.camera_id);
    EXPECT_LT((*camera.ImgFromCam(image.cam_from_world * corner) - view.corners[3].xy).norm(), 1e-9);
  }
  const nlohmann::json manifest = nlohmann::json::parse(ReadFile(out + "/manifest.json"));
  EXPECT_EQ(manifest["seed"], 4);
  EXPECT_EQ(manifest["scene"]["name"], "builtin:chessboard");
  EXPECT_EQ(manifest["scene"]["board"]["cols"], 7);
  EXPECT_EQ(manifest["trajectory"]["type"], "random");
  EXPECT_EQ(manifest["cameras"][0]["model"], "OPENCV");
  EXPECT_EQ(manifest["images"].size(), 3u);
  EXPECT_EQ(manifest["files"]["corners"], "corners.txt");
  EXPECT_NE(manifest["command_line"].get<std::string>().find("--seed 4"), std::string::npos);
}

// Same command and seed: byte-identical images, depth maps and gt files,
// whatever the number of threads (llvmpipe's and the resampling's).
TEST(MvgRender, SameSeedGivesByteIdenticalOutputsAcrossThreadCounts) {
  const std::string dir = MakeTempDir();
  const std::string common = "--views 3 --image-size 320x240 --camera-model OPENCV --camera-params 300,300,160,120,-0.15,0.02,0.001,0 "
                             "--noise-grey-levels 2 --blur-px 0.5 --seed 9 --triangles 20000 --texture-size 512 --min-overlap 0 -q";
  const auto a = RunCommand("env -u LP_NUM_THREADS " + Render(common + " --threads 1 --out " + dir + "/a"));
  const auto b = RunCommand("env -u LP_NUM_THREADS " + Render(common + " --threads 2 --out " + dir + "/b"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(a.err, "");  // --quiet.
  for (const std::string file : {"images/000001.png", "images/000003.png", "depth/000002.png.depth",
                                 "gt/cameras.txt", "gt/images.txt", "gt/points3D.txt"}) {
    const std::string bytes = ReadFile(dir + "/a/" + file);
    EXPECT_FALSE(bytes.empty()) << file;
    EXPECT_TRUE(bytes == ReadFile(dir + "/b/" + file)) << file << " differs";
  }
  const auto c = RunCommand(Render(common + " --seed 10 --out " + dir + "/c"));
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_FALSE(ReadFile(dir + "/a/images/000001.png") == ReadFile(dir + "/c/images/000001.png"));
}

TEST(MvgRender, TrajectoriesAndPosesFromAModel) {
  const std::string dir = MakeTempDir();
  // Two views of a trajectory overlap little (opposite orbit views, the two
  // ends of the walk): --min-overlap 0 lets them through for this plumbing test.
  for (const std::string trajectory : {"orbit", "forward", "random"}) {
    const auto result = RunCommand(Render("--trajectory " + trajectory + " --views 2 --image-size 160x120 --triangles 10000 --texture-size 256 "
                                          "--points-per-view 50 --min-overlap 0 -q --out " + dir + "/" + trajectory));
    EXPECT_EQ(result.exit_code, 0) << trajectory << ": " << result.err;
  }
  // Re-render the poses of the orbit's gt model: same poses, same images.
  const auto replay = RunCommand(Render("--model " + dir + "/orbit/gt --triangles 10000 --texture-size 256 --points-per-view 50 -q --out " +
                                        dir + "/replay"));
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  EXPECT_TRUE(ReadFile(dir + "/orbit/images/000002.png") == ReadFile(dir + "/replay/images/000002.png"));
  Reconstruction a, b;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(dir + "/orbit/gt", &a, &error)) << error;
  ASSERT_TRUE(ReadColmapModel(dir + "/replay/gt", &b, &error)) << error;
  EXPECT_EQ(a.images.at(2).cam_from_world.translation, b.images.at(2).cam_from_world.translation);
}

TEST(MvgRender, FacadeSaysWhatRepeats) {
  const std::string out = MakeTempDir() + "/facade";
  const auto result = RunCommand(Render("--scene builtin:facade --views 6 --size 160x120 --texture-size 256 "
                                        "--points-per-view 50 -q --out " + out));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const nlohmann::json manifest = nlohmann::json::parse(ReadFile(out + "/manifest.json"));
  EXPECT_EQ(manifest["scene"]["name"], "builtin:facade");
  EXPECT_EQ(manifest["scene"]["repetition"], "80 identical windows (one texture)");
}

TEST(MvgRender, GltfSceneRenders) {
  const std::string out = MakeTempDir() + "/duck";
  const auto result = RunCommand(Render("--scene " + DataPath("gltf/Duck/Duck.glb") +
                                        " --trajectory random --views 2 --image-size 200x150 -q --out " + out));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  Reconstruction gt;
  std::string error;
  ASSERT_TRUE(ReadColmapModel(out + "/gt", &gt, &error)) << error;
  EXPECT_GT(gt.points3D.size(), 50u);
}

TEST(MvgRender, ErrorsNameTheCause) {
  const std::string dir = MakeTempDir();
  struct Case { std::string args; int code; std::string message; };
  // A model whose only camera looks away from the scene.
  Reconstruction away;
  away.cameras[1] = Camera::Create(1, CameraModelId::kPinhole, 64, 48, {50, 50, 32, 24});
  Image image;
  image.image_id = 1;
  image.camera_id = 1;
  image.name = "away.png";
  // Centre at (0, 0, 5) looking along +z, away from the box at the origin.
  image.cam_from_world = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -5));
  away.images[1] = image;
  std::string error;
  ASSERT_EQ(RunCommand("mkdir -p " + dir + "/away").exit_code, 0);
  ASSERT_TRUE(WriteColmapModel(away, dir + "/away", ModelFormat::kText, &error)) << error;
  const std::string box = DataPath("gltf/BoxTextured/");
  ASSERT_EQ(RunCommand("mkdir -p " + dir + "/notex && cp '" + box + "BoxTextured.gltf' '" + box + "BoxTextured0.bin' " +
                       dir + "/notex/").exit_code, 0);
  test::WriteFile(dir + "/empty.gltf", R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}]})");
  const std::vector<Case> cases = {
      {"--scene " + dir + "/missing.glb", 1, "scene file does not exist"},
      {"--scene " + dir + "/notex/BoxTextured.gltf", 1, "CesiumLogoFlat.png"},
      {"--scene " + dir + "/empty.gltf", 1, "no triangles"},
      {"--scene builtin:nothing", 1, "unknown builtin scene"},
      {"--scene " + box + "BoxTextured.glb --model " + dir + "/away", 1, "sees nothing of the scene"},
      {"--camera-model OPENCV --camera-params 1,2,3", 1, "--camera-params: OPENCV takes 8 params"},
      {"--camera-model FANCY", 1, "--camera-model: unknown model 'FANCY'"},
      {"--size 640", 1, "--image-size must be WxH"},  // --size: the documented alias.
      {"--image-size 4x4", 1, "--image-size must be between 8x8 and 8192x8192"},
      {"--scene builtin:chessboard --board 9x6", 1, "--board: expected chessboard:COLSxROWS:SQUARE"},
      {"--scene builtin:chessboard --board charuco:5x4:0.04:0.03", 1, "the scene builtin:chessboard draws a chessboard"},
      {"--board chessboard:9x6:0.04", 1, "--board belongs to the board scenes"},
      {"--trajectory spiral", 2, "spiral"},
      {"--min-depth 50", 1, "view 1 of 2 cannot be placed: every placement tried has more than 10% of the image nearer than 50 m"},
      {"--trajectory forward --views 2", 1, "view 2 of 2 cannot be placed: the clear placements overlap the previous view by at most"},
      {"--min-overlap 1.5", 2, "min-overlap"},
      {"--no-such-flag", 2, "no-such-flag"},
  };
  for (const Case& c : cases) {
    // The case's options come last: a repeated option's last value wins.
    const auto result = RunCommand(Render("--views 2 --image-size 64x48 --out " + dir + "/out " + c.args));
    EXPECT_EQ(result.exit_code, c.code) << c.args << "\n" << result.err;
    EXPECT_NE(result.err.find("error: "), std::string::npos) << c.args << "\n" << result.err;
    EXPECT_NE(result.err.find(c.message), std::string::npos) << c.args << "\n" << result.err;
  }
  const auto help = RunCommand(Render("--help"));
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("Examples:"), std::string::npos);
  EXPECT_NE(help.out.find("--trajectory"), std::string::npos);
}

}  // namespace
}  // namespace mvg
