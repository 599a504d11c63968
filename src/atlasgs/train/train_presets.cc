// Presets are data: JSON overrides of the reference defaults in train_options.h. Schedules are
// fractions of `iterations`, so changing the iteration count keeps every preset consistent.
#include <map>

#include "atlasgs/train/train_options.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

const char* const kPresets = R"json({
  "paper": {},
  "fast": {
    "iterations": 3000,
    "anchor": {"voxel_size": 0.02},
    "log_every": 25
  },
  "test": {
    "iterations": 120,
    "anchor": {"voxel_size": 0.05, "num_offsets": 5},
    "growth": {"interval": 0.05},
    "2dgs": {"interval": 0.05, "opacity_reset_interval": 1.0},
    "checkpoints": [0.5, 1.0],
    "log_every": 20
  }
})json";

const nlohmann::json& Presets() {
  static const nlohmann::json presets = nlohmann::json::parse(kPresets);
  return presets;
}

}  // namespace

std::vector<std::string> PresetNames() {
  std::vector<std::string> names;
  for (const auto& [name, value] : Presets().items()) names.push_back(name);
  return names;
}

TrainOptions PresetOptions(const std::string& name) {
  ATLASGS_CHECK(Presets().contains(name), "unknown preset '", name, "' (choose paper, fast or test)");
  TrainOptions options;
  ApplyJson(options, Presets().at(name), "preset " + name);
  options.preset = name;
  return options;
}

}  // namespace atlasgs
