// libFuzzer harness: a training configuration as `train --config FILE` and a run's config.json give
// it: JSON text applied over the fast preset (ApplyJson), then validated as a run would be.
#include <nlohmann/json.hpp>

#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/train/train_options.h"
#include "atlasgs/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;  // the CLI answers "not valid JSON" before any option is read
  try {
    atlasgs::TrainOptions options = atlasgs::PresetOptions("fast");
    atlasgs::ApplyJson(options, j, "config.json");
    options.Validate();
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
