// libFuzzer harness: sparse/structure_normal.txt (the reference's 5 floats).
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/scene/dataset.h"
#include "atlasgs/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = atlasgs::fuzz::ScratchDir() / "structure_normal.txt";
  atlasgs::fuzz::WriteBytes(path, data, size);
  try {
    (void)atlasgs::ReadStructureFile(path);
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
