// libFuzzer harness: one PLY file, read as a point cloud (ATLASGS_FUZZ_PLY_MESH undefined: the SfM
// cloud of a plain COLMAP or MonoSDF scene) or as a triangle mesh (the GT and predicted meshes of eval).
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = atlasgs::fuzz::ScratchDir() / "input.ply";
  atlasgs::fuzz::WriteBytes(path, data, size);
  try {
#ifdef ATLASGS_FUZZ_PLY_MESH
    (void)atlasgs::ReadMeshPly(path);
#else
    (void)atlasgs::ReadPointCloudPly(path);
#endif
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
