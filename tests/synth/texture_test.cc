// No two surfaces of a builtin scene share texture content, unless the scene
// repeats on purpose (builtin:facade). Checked on the texture data itself:
// 1. every textured triangle's texture coordinates lie in [0, 1] (no wrapping
//    that would repeat a texture within a surface);
// 2. the texture map is injective: rasterizing every triangle's UV footprint
//    onto its texture's texel grid (texel centres strictly inside), no texel
//    is covered twice, so no two surface points sample the same texel, within
//    a mesh or across meshes sharing a texture;
// 3. no content is copied between or within textures: no 8 x 8 texel block
//    with contrast (not one flat colour) of any texture, at the aligned
//    positions (multiples of 8), appears at any other position of any texture
//    of the scene, so no region of 15 x 15 texels or more is shown twice.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <unordered_map>

#include "synth/procedural.h"

namespace mvg::synth {
namespace {

// Texels covered by more than one triangle, and triangles with UVs outside [0, 1].
struct UvReport {
  size_t texels_covered = 0;
  size_t texels_covered_twice = 0;
  size_t triangles_outside_unit_square = 0;
};

UvReport CheckUvFootprints(const Scene& scene) {
  UvReport report;
  std::vector<std::vector<uint8_t>> coverage(scene.textures.size());
  for (size_t t = 0; t < scene.textures.size(); ++t) {
    coverage[t].assign(static_cast<size_t>(scene.textures[t].width) * scene.textures[t].height, 0);
  }
  for (const Mesh& mesh : scene.meshes) {
    if (mesh.material < 0 || scene.materials[mesh.material].texture < 0) continue;
    const int t = scene.materials[mesh.material].texture;
    const int w = scene.textures[t].width, h = scene.textures[t].height;
    for (size_t k = 0; k + 2 < mesh.indices.size(); k += 3) {
      Eigen::Vector2d uv[3];
      bool outside = false;
      for (int v = 0; v < 3; ++v) {
        uv[v] = mesh.uvs[mesh.indices[k + v]].cast<double>();
        outside = outside || uv[v].minCoeff() < 0 || uv[v].maxCoeff() > 1;
        uv[v] = uv[v].cwiseProduct(Eigen::Vector2d(w, h));  // Texel units: centre of texel (x, y) at (x + 0.5, y + 0.5).
      }
      report.triangles_outside_unit_square += outside;
      const double area = (uv[1] - uv[0]).x() * (uv[2] - uv[0]).y() - (uv[1] - uv[0]).y() * (uv[2] - uv[0]).x();
      if (std::abs(area) < 1e-12) continue;
      const int x0 = std::max(0, static_cast<int>(std::floor(std::min({uv[0].x(), uv[1].x(), uv[2].x()}))));
      const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({uv[0].x(), uv[1].x(), uv[2].x()}))));
      const int y0 = std::max(0, static_cast<int>(std::floor(std::min({uv[0].y(), uv[1].y(), uv[2].y()}))));
      const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({uv[0].y(), uv[1].y(), uv[2].y()}))));
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const Eigen::Vector2d p(x + 0.5, y + 0.5);
          bool inside = true;
          for (int e = 0; e < 3 && inside; ++e) {
            const Eigen::Vector2d a = uv[e], b = uv[(e + 1) % 3];
            const double edge = ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x()) / area;
            inside = edge > 1e-6;  // Strictly inside: texels on a shared edge belong to neither.
          }
          if (!inside) continue;
          uint8_t& count = coverage[t][static_cast<size_t>(y) * w + x];
          report.texels_covered += count == 0;
          report.texels_covered_twice += count == 1;
          count = static_cast<uint8_t>(std::min(count + 1, 2));
        }
      }
    }
  }
  return report;
}

constexpr int kBlock = 8;

uint64_t BlockHash(const Texture& texture, int x, int y) {
  uint64_t hash = 1469598103934665603ull;  // FNV-1a over the block's RGB bytes.
  for (int r = 0; r < kBlock; ++r) {
    const uint8_t* p = &texture.rgba[(static_cast<size_t>(y + r) * texture.width + x) * 4];
    for (int c = 0; c < kBlock * 4; ++c) {
      if (c % 4 == 3) continue;
      hash = (hash ^ p[c]) * 1099511628211ull;
    }
  }
  return hash;
}

bool HasContrast(const Texture& texture, int x, int y) {
  for (int channel = 0; channel < 3; ++channel) {
    int lo = 255, hi = 0;
    for (int r = 0; r < kBlock; ++r) {
      for (int c = 0; c < kBlock; ++c) {
        const int v = texture.rgba[(static_cast<size_t>(y + r) * texture.width + x + c) * 4 + channel];
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
    if (hi - lo >= 8) return true;
  }
  return false;
}

bool SameBlock(const Texture& a, int ax, int ay, const Texture& b, int bx, int by) {
  for (int r = 0; r < kBlock; ++r) {
    if (std::memcmp(&a.rgba[(static_cast<size_t>(ay + r) * a.width + ax) * 4],
                    &b.rgba[(static_cast<size_t>(by + r) * b.width + bx) * 4], kBlock * 4) != 0) {
      return false;
    }
  }
  return true;
}

// Number of aligned blocks with contrast found again elsewhere, and how many were looked for.
std::pair<size_t, size_t> CountRepeatedBlocks(const Scene& scene) {
  struct Where { int texture, x, y; };
  std::unordered_multimap<uint64_t, Where> aligned;
  for (int t = 0; t < static_cast<int>(scene.textures.size()); ++t) {
    const Texture& texture = scene.textures[t];
    for (int y = 0; y + kBlock <= texture.height; y += kBlock) {
      for (int x = 0; x + kBlock <= texture.width; x += kBlock) {
        if (HasContrast(texture, x, y)) aligned.emplace(BlockHash(texture, x, y), Where{t, x, y});
      }
    }
  }
  std::vector<std::vector<bool>> repeated(scene.textures.size());
  size_t num_repeated = 0;
  for (int t = 0; t < static_cast<int>(scene.textures.size()); ++t) {
    const Texture& texture = scene.textures[t];
    for (int y = 0; y + kBlock <= texture.height; ++y) {
      for (int x = 0; x + kBlock <= texture.width; ++x) {
        const auto [begin, end] = aligned.equal_range(BlockHash(texture, x, y));
        for (auto it = begin; it != end; ++it) {
          const Where& w = it->second;
          if (w.texture == t && w.x == x && w.y == y) continue;
          if (SameBlock(scene.textures[w.texture], w.x, w.y, texture, x, y)) {
            ++num_repeated;
            break;
          }
        }
      }
    }
  }
  return {num_repeated, aligned.size()};
}

TEST(UniqueTextures, CourtyardOverManySeeds) {
  for (uint64_t seed = 0; seed < 12; ++seed) {
    const Scene scene = MakeCourtyardScene(seed, {24, 6, 256, 20000});
    const UvReport uv = CheckUvFootprints(scene);
    EXPECT_EQ(uv.triangles_outside_unit_square, 0u) << "seed " << seed;
    EXPECT_EQ(uv.texels_covered_twice, 0u) << "seed " << seed << ": texels sampled by two surfaces";
    EXPECT_GT(uv.texels_covered, 50000u) << "seed " << seed;
    const auto [repeated, blocks] = CountRepeatedBlocks(scene);
    EXPECT_EQ(repeated, 0u) << "seed " << seed << ": blocks shown twice";
    EXPECT_GT(blocks, 1000u) << "seed " << seed;
    EXPECT_TRUE(scene.repetition.empty());
  }
}

TEST(UniqueTextures, DefaultCourtyardMapsEveryTexelOnce) {
  const Scene scene = MakeCourtyardScene(0);
  const UvReport uv = CheckUvFootprints(scene);
  EXPECT_EQ(uv.triangles_outside_unit_square, 0u);
  EXPECT_EQ(uv.texels_covered_twice, 0u);
  std::printf("default courtyard: %zu textures, %zu texels mapped once\n", scene.textures.size(), uv.texels_covered);
}

// The board scenes: each board its own texture (the cube's faces with
// disjoint markers), mapped once. Their squares repeat by design, which is
// what a calibration target is, so the block check does not apply.
TEST(UniqueTextures, BoardsMapEveryTexelOnce) {
  for (const Scene& scene : {MakeCharucoScene(10, 7, 0.04, 0.028, 6, "DICT_5X5_250", 16),
                             MakeCharucoCubeScene(8, 6, 0.04, 0.028, 6, "DICT_5X5_250", 16)}) {
    const UvReport uv = CheckUvFootprints(scene);
    EXPECT_EQ(uv.triangles_outside_unit_square, 0u) << scene.name;
    EXPECT_EQ(uv.texels_covered_twice, 0u) << scene.name;
    EXPECT_GT(uv.texels_covered, 1000u) << scene.name;
  }
}

// The block check finds a region copied into another texture at an odd offset.
TEST(UniqueTextures, BlockCheckFindsACopiedRegion) {
  Scene scene = MakeCourtyardScene(4, {24, 6, 256, 20000});
  ASSERT_EQ(CountRepeatedBlocks(scene).first, 0u);
  const Texture& ground = scene.textures[0];
  Texture& wall = scene.textures[1];
  for (int y = 0; y < 24; ++y) {
    std::memcpy(&wall.rgba[(static_cast<size_t>(y + 13) * wall.width + 37) * 4],
                &ground.rgba[(static_cast<size_t>(y + 40) * ground.width + 64) * 4], 24 * 4);
  }
  EXPECT_GT(CountRepeatedBlocks(scene).first, 0u);
}

// The checks can fail: the facade's windows all show one texture, and it says so.
TEST(UniqueTextures, FacadeRepeatsOnPurpose) {
  const Scene scene = MakeFacadeScene(3, {24, 6, 256, 20000});
  EXPECT_FALSE(scene.repetition.empty());
  const UvReport uv = CheckUvFootprints(scene);
  EXPECT_GT(uv.texels_covered_twice, 1000u);
}

}  // namespace
}  // namespace mvg::synth
