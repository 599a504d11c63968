#include "atlasgs/cli/command.h"

#include <algorithm>
#include <csignal>
#include <map>

#include "atlasgs/util/interrupt.h"

namespace atlasgs {
namespace {
std::map<std::string, CommandSetup>& Registry() {
  static std::map<std::string, CommandSetup> registry;  // sorted: stable --help order
  return registry;
}
void OnInterrupt(int) { InterruptFlag() = true; }
}  // namespace

const std::atomic<bool>* InterruptFlagOnSignals() {
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  return &InterruptFlag();
}

CommandRegistration::CommandRegistration(const char* name, CommandSetup setup) { Registry()[name] = setup; }

std::vector<std::pair<CLI::App*, CommandRunner>> SetupCommands(CLI::App& app) {
  std::vector<std::pair<CLI::App*, CommandRunner>> out;
  for (const auto& [name, setup] : Registry()) {
    const size_t before = app.get_subcommands({}).size();
    CommandRunner run = setup(app);
    auto subs = app.get_subcommands({});
    out.emplace_back(subs.size() > before ? subs.back() : nullptr, std::move(run));
  }
  return out;
}

}  // namespace atlasgs
