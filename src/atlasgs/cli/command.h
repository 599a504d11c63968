// Subcommand registry for the `atlasgs` executable. A command file defines
//   static const atlasgs::CommandRegistration kReg{"name", &Setup};
// where Setup adds a CLI11 subcommand and returns the function that runs it.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace atlasgs {

using CommandRunner = std::function<int()>;
using CommandSetup = CommandRunner (*)(CLI::App& app);

struct CommandRegistration {
  CommandRegistration(const char* name, CommandSetup setup);
};

// Registers every command with `app`; returns (subcommand, runner) pairs in registration order.
std::vector<std::pair<CLI::App*, CommandRunner>> SetupCommands(CLI::App& app);

}  // namespace atlasgs
