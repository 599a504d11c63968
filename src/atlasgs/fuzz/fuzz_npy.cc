// libFuzzer harness: one .npy file (ParseNpy on the bytes, then the conversion the priors use).
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const atlasgs::NpyArray a = atlasgs::ParseNpy(std::vector<uint8_t>(data, data + size), "fuzz.npy");
    (void)a.ToFloat();
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
