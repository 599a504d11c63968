// libFuzzer harness: one image file through the decoders the readers use (PNG, JPEG and the other
// formats stb_image reads): the header probe, then the full decode.
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = atlasgs::fuzz::ScratchDir() / "input.png";
  atlasgs::fuzz::WriteBytes(path, data, size);
  try {
    int w = 0, h = 0;
    atlasgs::ReadImageSize(path, &w, &h);
    (void)atlasgs::ReadImage(path, 3);
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
