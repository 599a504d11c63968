// Subcommand registry for the `atlasgs` executable. A command file defines
//   static const atlasgs::CommandRegistration kReg{"name", &Setup};
// where Setup adds a CLI11 subcommand and returns the function that runs it.
#pragma once

#include <CLI/CLI.hpp>

#include <atomic>
#include <functional>
#include <string>

namespace atlasgs {

using CommandRunner = std::function<int()>;
using CommandSetup = CommandRunner (*)(CLI::App& app);

struct CommandRegistration {
  CommandRegistration(const char* name, CommandSetup setup);
};

// Installs the Ctrl-C (SIGINT) and SIGTERM handlers that set the process's interrupt flag
// (util/interrupt.h) and returns it, for long commands that stop cleanly with a checkpoint (train,
// ablate); the set-up before training polls it too.
const std::atomic<bool>* InterruptFlagOnSignals();

// Registers every command with `app`; returns (subcommand, runner) pairs in registration order.
std::vector<std::pair<CLI::App*, CommandRunner>> SetupCommands(CLI::App& app);

}  // namespace atlasgs
