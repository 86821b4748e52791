// COLMAP models: MVG_FUZZ_BINARY picks cameras/images/points3D .bin, else
// .txt; the three files are the input's parts (fuzz_util.h).
#include "fuzz/fuzz_util.h"
#include "lib/io/colmap_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<std::string> parts = mvg::fuzz::SplitParts(data, size, 3);
#ifdef MVG_FUZZ_BINARY
  const char* ext = ".bin";
#else
  const char* ext = ".txt";
#endif
  const char* names[3] = {"cameras", "images", "points3D"};
  for (int k = 0; k < 3; ++k) mvg::fuzz::WriteScratch(names[k] + std::string(ext), parts[k]);
  mvg::Reconstruction model;
  std::string error;
#ifdef MVG_FUZZ_BINARY
  mvg::ReadColmapModelBinary(mvg::fuzz::ScratchDir(), &model, &error);
#else
  mvg::ReadColmapModelText(mvg::fuzz::ScratchDir(), &model, &error);
#endif
  return 0;
}
