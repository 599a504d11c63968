// `atlasgs version`: build information.
#include <torch/torch.h>

#include <iostream>

#include "atlasgs/cli/command.h"

namespace atlasgs {
namespace {
CommandRunner Setup(CLI::App& app) {
  app.add_subcommand("version", "Print version and build information");
  return [] {
    std::cout << "atlasgs 0.1.0 (libtorch " << TORCH_VERSION << ", " << at::get_num_threads()
              << " intra-op threads)\n";
    return 0;
  };
}
const CommandRegistration kRegistration{"version", &Setup};
}  // namespace
}  // namespace atlasgs
