// libFuzzer harness: a COLMAP model, three files framed as parts (fuzz_input.h): cameras, images,
// points3D, in the binary format (ATLASGS_FUZZ_COLMAP_TEXT undefined) or the text format; then the
// conversion of every camera to atlasgs intrinsics, as the dataset readers do.
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
#ifdef ATLASGS_FUZZ_COLMAP_TEXT
  const char* names[3] = {"cameras.txt", "images.txt", "points3D.txt"};
#else
  const char* names[3] = {"cameras.bin", "images.bin", "points3D.bin"};
#endif
  const std::filesystem::path dir = atlasgs::fuzz::ScratchDir() / "sparse";
  std::filesystem::create_directories(dir);
  const auto parts = atlasgs::fuzz::SplitParts(data, size, 3);
  for (int i = 0; i < 3; ++i) atlasgs::fuzz::WriteBytes(dir / names[i], parts[i]);
  try {
#ifdef ATLASGS_FUZZ_COLMAP_TEXT
    const atlasgs::ColmapModel model = atlasgs::ReadColmapModelText(dir);
#else
    const atlasgs::ColmapModel model = atlasgs::ReadColmapModelBinary(dir);
#endif
    for (const auto& [id, camera] : model.cameras) (void)atlasgs::ColmapCameraToIntrinsics(camera, "fuzz");
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
