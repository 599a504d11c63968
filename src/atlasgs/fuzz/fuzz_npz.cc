// libFuzzer harness: one .npz archive (zip of .npy members), as the semantics and MonoSDF cameras come.
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = atlasgs::fuzz::ScratchDir() / "input.npz";
  atlasgs::fuzz::WriteBytes(path, data, size);
  try {
    for (const auto& [name, array] : atlasgs::ReadNpz(path)) (void)array.ToFloat();
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
