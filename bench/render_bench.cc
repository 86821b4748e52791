// Frames per second of the rendering rig on the default scene (builtin
// courtyard, ~100k triangles), end to end: rasterization, readback, and for
// distorted cameras the resampling through the model; PNG encoding and
// writing measured separately. Run: build/bench/render_bench
// (items_per_second = frames per second, wall clock; the CPU column is the
// whole process's CPU time per frame, llvmpipe's threads included, which is
// what a busy machine still lets one compare).
#include <benchmark/benchmark.h>

#include <memory>
#include <unistd.h>

#include "synth/dataset.h"
#include "synth/procedural.h"
#include "synth/trajectory.h"

namespace mvg::synth {
namespace {

struct Rig {
  Scene scene;
  std::unique_ptr<GlRenderer> gl;
  std::vector<Rigid3d> poses;
};

Rig& SharedRig() {
  static Rig* rig = [] {
    auto* r = new Rig;
    r->scene = MakeCourtyardScene(0);
    std::string error;
    r->gl = GlRenderer::Create(2, &error);
    if (!r->gl || !r->gl->Upload(r->scene, &error)) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      std::exit(1);
    }
    r->poses = OrbitTrajectory(r->scene, 36, 20, 0);
    return r;
  }();
  return *rig;
}

Camera BenchCamera(int width, int height, bool distorted) {
  if (!distorted) return Camera::Create(1, CameraModelId::kPinhole, width, height, {0.9 * width, 0.9 * width, width / 2.0, height / 2.0});
  return Camera::Create(1, CameraModelId::kOpenCV, width, height,
                        {0.9 * width, 0.9 * width, width / 2.0, height / 2.0, -0.2, 0.05, 0.001, -0.001});
}

void BM_RenderView(benchmark::State& state) {
  Rig& rig = SharedRig();
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const bool distorted = state.range(2) != 0;
  const bool with_depth = state.range(4) != 0;
  ViewRenderOptions options;
  options.supersample = static_cast<int>(state.range(3));
  options.threads = 2;
  ViewRenderer renderer(rig.gl.get(), BenchCamera(width, height, distorted), options);
  RgbImage image;
  DepthMap depth;
  std::string error;
  const Eigen::AlignedBox3d bounds = rig.scene.Bounds();
  size_t k = 0;
  for (auto _ : state) {
    const Rigid3d& pose = rig.poses[k++ % rig.poses.size()];
    double near_z, far_z;
    ClipPlanes(bounds, pose, &near_z, &far_z);
    if (!renderer.Render(pose, near_z, far_z, &image, with_depth ? &depth : nullptr, &error)) {
      state.SkipWithError(error.c_str());
      break;
    }
    benchmark::DoNotOptimize(image.rgb.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["virtual_w"] = renderer.virtual_view().width;
  state.counters["virtual_h"] = renderer.virtual_view().height;
}
// Args: width, height, distorted (OPENCV), supersample, exact depth (with the
// triangle-id buffer, as mvg-render always does) or the image alone.
BENCHMARK(BM_RenderView)
    ->Args({640, 480, 0, 1, 1})
    ->Args({640, 480, 1, 1, 1})
    ->Args({1920, 1080, 0, 1, 1})
    ->Args({1920, 1080, 1, 1, 1})
    ->Args({640, 480, 0, 1, 0})
    ->Args({640, 480, 1, 1, 0})
    ->Args({1920, 1080, 0, 1, 0})
    ->Args({1920, 1080, 1, 1, 0})
    ->Args({640, 480, 0, 2, 1})
    ->Args({640, 480, 1, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()  // "CPU" = all threads, llvmpipe's included.
    ->UseRealTime()
    ->MinTime(2.0);

void BM_WritePng(benchmark::State& state) {
  Rig& rig = SharedRig();
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  ViewRenderOptions options;
  ViewRenderer renderer(rig.gl.get(), BenchCamera(width, height, false), options);
  RgbImage image;
  DepthMap depth;
  std::string error;
  double near_z, far_z;
  ClipPlanes(rig.scene.Bounds(), rig.poses[0], &near_z, &far_z);
  renderer.Render(rig.poses[0], near_z, far_z, &image, &depth, &error);
  const std::string path = "/tmp/mvg_render_bench." + std::to_string(getpid()) + ".png";
  for (auto _ : state) {
    if (!WritePng(path, image, &error)) {
      state.SkipWithError(error.c_str());
      break;
    }
  }
  std::remove(path.c_str());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_WritePng)->Args({640, 480})->Args({1920, 1080})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mvg::synth

BENCHMARK_MAIN();
