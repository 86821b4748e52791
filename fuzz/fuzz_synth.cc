// The renderer's inputs: glTF scenes through our loader (MVG_FUZZ_GLTF; a
// .glb when the input starts with its magic) and corners.txt.
#include "fuzz/fuzz_util.h"
#include "synth/gltf_scene.h"
#include "synth/ground_truth.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input = mvg::fuzz::AsString(data, size);
  std::string error;
#ifdef MVG_FUZZ_GLTF
  const bool glb = input.compare(0, 4, "glTF") == 0;
  mvg::synth::Scene scene;
  mvg::synth::LoadGltfScene(mvg::fuzz::WriteScratch(glb ? "scene.glb" : "scene.gltf", input), &scene, &error);
#else
  mvg::synth::CornerTruth truth;
  mvg::synth::ReadCornerTruth(mvg::fuzz::WriteScratch("corners.txt", input), &truth, &error);
#endif
  return 0;
}
