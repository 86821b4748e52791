// glTF loading: the sample models load and render with their textures where
// they belong; bad files fail with the cause.
#include <gtest/gtest.h>

#include "synth/gltf_scene.h"
#include "synth/trajectory.h"
#include "synth/dataset.h"
#include "synth/view_renderer.h"
#include "tests/reliability/bad_files.h"
#include "tests/synth/synth_test_util.h"
#include "tests/test_util.h"

namespace mvg::synth {
namespace {

using mvg::test::DataPath;
using mvg::test::MakeTempDir;
using mvg::test::ReadFile;
using mvg::test::WriteFile;
using synth::test::SharedGl;

TEST(GltfScene, SampleModelsLoadTheSameAsGltfAndGlb) {
  struct Expected { const char* name; size_t meshes_at_least; size_t textures; };
  for (const Expected& e : {Expected{"BoxTextured", 1, 1}, Expected{"Duck", 1, 1}, Expected{"CesiumMilkTruck", 4, 2}}) {
    Scene gltf, glb;
    std::string error;
    const std::string base = DataPath(std::string("gltf/") + e.name + "/" + e.name);
    ASSERT_TRUE(LoadGltfScene(base + ".gltf", &gltf, &error)) << error;
    ASSERT_TRUE(LoadGltfScene(base + ".glb", &glb, &error)) << error;
    EXPECT_GE(gltf.meshes.size(), e.meshes_at_least) << e.name;
    EXPECT_EQ(gltf.textures.size(), e.textures) << e.name;
    EXPECT_EQ(gltf.NumTriangles(), glb.NumTriangles()) << e.name;
    EXPECT_GT(gltf.NumTriangles(), 0u);
    EXPECT_TRUE(gltf.Bounds().isApprox(glb.Bounds(), 1e-6)) << e.name;
    EXPECT_EQ(gltf.Validate(), "");
  }
  // The truck's two wheel nodes place one wheel mesh twice, 2.78 m apart.
  Scene truck;
  std::string error;
  ASSERT_TRUE(LoadGltfScene(DataPath("gltf/CesiumMilkTruck/CesiumMilkTruck.glb"), &truck, &error));
  EXPECT_NEAR(truck.Bounds().sizes().x(), 4.8, 0.5);
}

// Each rendered pixel of the Box must show the texel that the mesh's own
// texture coordinates put there: unproject it, find its triangle, interpolate
// the uv, compare with the texture. A vertically flipped texture must not fit.
TEST(GltfScene, BoxTextureAppearsWhereItsUvsPutIt) {
  Scene scene;
  std::string error;
  ASSERT_TRUE(LoadGltfScene(DataPath("gltf/BoxTextured/BoxTextured.gltf"), &scene, &error)) << error;
  GlRenderer& gl = SharedGl();
  ASSERT_TRUE(gl.Upload(scene, &error)) << error;
  const Camera camera = Camera::Create(1, CameraModelId::kPinhole, 320, 240, {300, 300, 160, 120});
  ViewRenderOptions options;
  options.supersample = 1;
  ViewRenderer renderer(&gl, camera, options);
  const Mesh& mesh = scene.meshes.at(0);
  const Texture& texture = scene.textures.at(scene.materials.at(mesh.material).texture);
  const auto texel = [&](Eigen::Vector2f uv, int c) {
    uv -= Eigen::Vector2f(std::floor(uv.x()), std::floor(uv.y()));  // REPEAT: the Box's uvs reach 6.
    const int x = std::clamp(static_cast<int>(uv.x() * texture.width), 0, texture.width - 1);
    const int y = std::clamp(static_cast<int>(uv.y() * texture.height), 0, texture.height - 1);
    return static_cast<int>(texture.rgba[(static_cast<size_t>(y) * texture.width + x) * 4 + c]);
  };
  std::vector<int> diffs, flipped_diffs;
  for (const Rigid3d& cam_from_world : OrbitTrajectory(scene, 3, 35, 2.2)) {
    ViewTruth view;
    view.camera = camera;
    view.cam_from_world = cam_from_world;
    RgbImage image;
    double near_z, far_z;
    ClipPlanes(scene.Bounds(), cam_from_world, &near_z, &far_z);
    ASSERT_TRUE(renderer.Render(cam_from_world, near_z, far_z, &image, &view.depth, &error)) << error;
    for (int row = 2; row < 238; row += 4) {
      for (int col = 2; col < 318; col += 4) {
        const Eigen::Vector2d xy(col + 0.5, row + 0.5);
        const std::optional<Eigen::Vector3d> point = UnprojectPixel(view, xy);
        if (!point) continue;
        for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
          const Eigen::Vector3d a = mesh.positions_in_world[mesh.indices[t]].cast<double>();
          const Eigen::Vector3d b = mesh.positions_in_world[mesh.indices[t + 1]].cast<double>();
          const Eigen::Vector3d c = mesh.positions_in_world[mesh.indices[t + 2]].cast<double>();
          const Eigen::Vector3d n = (b - a).cross(c - a);
          if (std::abs(n.normalized().dot(*point - a)) > 1e-4) continue;
          // Barycentric coordinates.
          const double area = n.norm();
          const double wa = n.normalized().dot((b - *point).cross(c - *point)) / area;
          const double wb = n.normalized().dot((c - *point).cross(a - *point)) / area;
          const double wc = 1 - wa - wb;
          if (wa < 0.02 || wb < 0.02 || wc < 0.02) continue;  // Away from edges.
          const Eigen::Vector2f uv = float(wa) * mesh.uvs[mesh.indices[t]] + float(wb) * mesh.uvs[mesh.indices[t + 1]] +
                                     float(wc) * mesh.uvs[mesh.indices[t + 2]];
          const Eigen::Vector2f flipped(uv.x(), 1 - uv.y());
          int d = 0, fd = 0;
          for (int ch = 0; ch < 3; ++ch) {
            const int pixel = image.rgb[(static_cast<size_t>(row) * 320 + col) * 3 + ch];
            d += std::abs(pixel - texel(uv, ch));
            fd += std::abs(pixel - texel(flipped, ch));
          }
          diffs.push_back(d);
          flipped_diffs.push_back(fd);
          break;
        }
      }
    }
  }
  ASSERT_GT(diffs.size(), 300u);
  std::sort(diffs.begin(), diffs.end());
  std::sort(flipped_diffs.begin(), flipped_diffs.end());
  const double mean = std::accumulate(diffs.begin(), diffs.end(), 0.0) / diffs.size();
  const double flipped_mean = std::accumulate(flipped_diffs.begin(), flipped_diffs.end(), 0.0) / flipped_diffs.size();
  std::printf("Box: %zu pixels, RGB difference to the texel at their uv: median %d mean %.1f; flipped v: mean %.1f\n",
              diffs.size(), diffs[diffs.size() / 2], mean, flipped_mean);
  EXPECT_LE(diffs[diffs.size() / 2], 6);
  EXPECT_LT(mean, 20);
  EXPECT_GT(flipped_mean, 3 * mean + 20);
}

// A one-triangle glTF with the given primitive JSON fields, buffer beside it.
std::string WriteTriangleGltf(const std::string& dir, const std::string& name, const std::string& primitive_extra,
                              const std::string& extra_top = "") {
  const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  WriteFile(dir + "/tri.bin", std::string(reinterpret_cast<const char*>(positions), sizeof(positions)));
  const std::string json = R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0})" + primitive_extra + R"(}]}],
    "buffers": [{"uri": "tri.bin", "byteLength": 36}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                   "min": [0, 0, 0], "max": [1, 1, 0]}])" + extra_top + "}";
  WriteFile(dir + "/" + name, json);
  return dir + "/" + name;
}

TEST(GltfScene, MinimalTriangleLoads) {
  const std::string dir = MakeTempDir();
  Scene scene;
  std::string error;
  ASSERT_TRUE(LoadGltfScene(WriteTriangleGltf(dir, "ok.gltf", ""), &scene, &error)) << error;
  EXPECT_EQ(scene.NumTriangles(), 1u);
  ASSERT_TRUE(LoadGltfScene(WriteTriangleGltf(dir, "strip.gltf", R"(, "mode": 5)"), &scene, &error)) << error;
  EXPECT_EQ(scene.NumTriangles(), 1u);
}

TEST(GltfScene, BadFilesFailWithTheCause) {
  const std::string dir = MakeTempDir();
  Scene scene;
  std::string error;
  EXPECT_FALSE(LoadGltfScene(WriteTriangleGltf(dir, "lines.gltf", R"(, "mode": 1)"), &scene, &error));
  EXPECT_NE(error.find("unsupported primitive mode 1 (LINES)"), std::string::npos) << error;
  EXPECT_FALSE(LoadGltfScene(WriteTriangleGltf(dir, "points.gltf", R"(, "mode": 0)"), &scene, &error));
  EXPECT_NE(error.find("POINTS"), std::string::npos) << error;
  // A primitive naming a material the file does not have (it used to be read
  // out of bounds).
  EXPECT_FALSE(LoadGltfScene(WriteTriangleGltf(dir, "nomaterial.gltf", R"(, "material": 5)"), &scene, &error));
  EXPECT_NE(error.find("primitive 0: refers to missing material 5"), std::string::npos) << error;

  // Offsets and counts that wrap or exceed the buffer (#16: a byteOffset near
  // 2^64 segfaulted, another read 8 bytes before the buffer, 500M indices
  // over a 36-byte buffer allocated 2 GB before failing).
  const auto with_accessor = [&](const std::string& name, const std::string& from, const std::string& to,
                                 const std::string& primitive_extra = "") {
    const std::string path = WriteTriangleGltf(dir, name, primitive_extra);
    std::string json = ReadFile(path);
    const size_t at = json.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) json.replace(at, from.size(), to);
    WriteFile(path, json);
    return path;
  };
  for (const char* offset : {"18446744073709551600", "18446744073709551608", "4294967296", "36", "25"}) {
    const std::string path = with_accessor("offset.gltf", R"("bufferView": 0,)",
                                           std::string(R"("bufferView": 0, "byteOffset": )") + offset + ",");
    EXPECT_FALSE(LoadGltfScene(path, &scene, &error)) << offset;
    EXPECT_NE(error.find("accessor 0"), std::string::npos) << offset << ": " << error;
  }
  EXPECT_FALSE(LoadGltfScene(with_accessor("viewoffset.gltf", R"("byteOffset": 0, "byteLength": 36)",
                                           R"("byteOffset": 18446744073709551608, "byteLength": 44)"),
                             &scene, &error));
  EXPECT_NE(error.find("accessor 0"), std::string::npos) << error;
  const std::string many = with_accessor("manyindices.gltf", R"("min": [0, 0, 0], "max": [1, 1, 0]})",
                                         R"("min": [0, 0, 0], "max": [1, 1, 0]},
                   {"bufferView": 0, "componentType": 5125, "count": 500000000, "type": "SCALAR"})",
                                         R"(, "indices": 1)");
  EXPECT_FALSE(LoadGltfScene(many, &scene, &error));
  EXPECT_NE(error.find("accessor 1 reads past the end of its buffer (count 500000000"), std::string::npos) << error;
  EXPECT_FALSE(LoadGltfScene(with_accessor("noview.gltf", R"("bufferView": 0,)", ""), &scene, &error));
  EXPECT_NE(error.find("accessor 0 has no buffer view"), std::string::npos) << error;

  WriteFile(dir + "/empty.gltf", R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": []}]})");
  EXPECT_FALSE(LoadGltfScene(dir + "/empty.gltf", &scene, &error));
  EXPECT_NE(error.find("no triangles"), std::string::npos) << error;

  // BoxTextured without its PNG beside it.
  const std::string box = DataPath("gltf/BoxTextured/");
  ASSERT_EQ(mvg::test::RunCommand("cp '" + box + "BoxTextured.gltf' '" + box + "BoxTextured0.bin' '" + dir + "/'").exit_code, 0);
  EXPECT_FALSE(LoadGltfScene(dir + "/BoxTextured.gltf", &scene, &error));
  EXPECT_NE(error.find("CesiumLogoFlat.png"), std::string::npos) << error;

  // Its texture claiming 30000x30000 pixels, and one that is a BMP: refused
  // before stb_image decodes them (fuzz_gltf: a 25 KB .glb whose image
  // claimed a huge size allocated 2 GB).
  WriteFile(dir + "/CesiumLogoFlat.png", mvg::test::PngHeaderOnly(30000, 30000));
  EXPECT_FALSE(LoadGltfScene(dir + "/BoxTextured.gltf", &scene, &error));
  EXPECT_NE(error.find("30000x30000 pixels, more than the 67 megapixels"), std::string::npos) << error;
  WriteFile(dir + "/CesiumLogoFlat.png", std::string("BM\x36\x00\x00\x00\x00\x00\x00\x00\x36\x00\x00\x00", 14));
  EXPECT_FALSE(LoadGltfScene(dir + "/BoxTextured.gltf", &scene, &error));
  EXPECT_NE(error.find("neither a PNG nor a JPEG"), std::string::npos) << error;
  // The real texture with its second chunk claiming 2^31 bytes (stb_image
  // grew its buffer to that before reading: 2 GB, found by fuzz_gltf).
  std::string png = ReadFile(box + "CesiumLogoFlat.png");
  ASSERT_GT(png.size(), 40u);
  png.replace(33, 4, std::string("\x80\x00\x00\x00", 4));
  WriteFile(dir + "/CesiumLogoFlat.png", png);
  EXPECT_FALSE(LoadGltfScene(dir + "/BoxTextured.gltf", &scene, &error));
  EXPECT_NE(error.find("claims 2147483648 bytes, past the end of the image"), std::string::npos) << error;
  // The .glb with its image's buffer view moved to reach 155 bytes past its
  // buffer (tinygltf hands such a view to the image loader unchecked:
  // fuzz_gltf found it read past the buffer).
  std::string glb = ReadFile(box + "BoxTextured.glb");
  const size_t view = glb.find(R"("byteLength":23516,"byteOffset":840)");
  ASSERT_NE(view, std::string::npos);
  glb.replace(view, 35, R"("byteLength":23516,"byteOffset":999)");
  WriteFile(dir + "/past.glb", glb);
  EXPECT_FALSE(LoadGltfScene(dir + "/past.glb", &scene, &error));
  EXPECT_NE(error.find("buffer view 3 (offset 999, length 23516) reaches past the end of buffer 0 (24360 bytes)"),
            std::string::npos) << error;

  EXPECT_FALSE(LoadGltfScene(dir + "/does_not_exist.glb", &scene, &error));
  EXPECT_NE(error.find("does_not_exist.glb"), std::string::npos) << error;
  WriteFile(dir + "/garbage.gltf", "{ not json");
  EXPECT_FALSE(LoadGltfScene(dir + "/garbage.gltf", &scene, &error));
}

}  // namespace
}  // namespace mvg::synth
