// atlasgs: surface reconstruction with Atlanta-world structured 2D Gaussian surfels.
#include <csignal>
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/util/allocator.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/interrupt.h"
#include "atlasgs/util/log.h"

int main(int argc, char** argv) {
  atlasgs::ConfigureHeapForLargeTensors();
  // Over a file-size limit (ulimit -f) a write then fails with EFBIG and becomes an error naming
  // the file, instead of SIGXFSZ killing the process mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{"atlasgs: Atlanta-world structured 2D Gaussian surfels for indoor and urban surfaces"};
  app.require_subcommand(1);
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "Debug logging");
  auto commands = atlasgs::SetupCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (verbose) atlasgs::SetLogLevel(atlasgs::LogLevel::kDebug);
  try {
    for (auto& [sub, run] : commands)
      if (sub && sub->parsed()) return run();
  } catch (const atlasgs::Interrupted& e) {
    std::cerr << e.what() << std::endl;
    return 130;  // the shell's status for a command ended by SIGINT
  } catch (const atlasgs::Error& e) {
    std::cerr << "error: " << e.what() << std::endl;
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
