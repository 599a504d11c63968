// libFuzzer harness: one ScanNet `.sens` stream (capture/scannet_sens.h): the header, the frame index
// and every frame's colour (JPEG, PNG or raw) and depth (zlib or raw), as `atlasgs import scannet`
// reads them. Each frame decodes to at most the header's image size, so a frame count or a size
// field that lies is an error, never a huge allocation.
#include "atlasgs/capture/scannet_sens.h"
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = atlasgs::fuzz::ScratchDir() / "input.sens";
  atlasgs::fuzz::WriteBytes(path, data, size);
  try {
    atlasgs::SensReader reader(path);
    for (size_t i = 0; i < reader.frames().size() && i < 4; ++i) {
      (void)reader.frames()[i].HasValidPose();
      try {
        (void)reader.Color(i);
      } catch (const atlasgs::Error&) {  // one bad frame: the import names it and goes on
      }
      (void)reader.DepthUnits(i);
    }
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
