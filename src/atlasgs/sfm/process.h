// Running an external program (COLMAP) without a shell: the arguments are passed as a vector, so
// paths with spaces or shell characters need no quoting, and stdout + stderr go to one log file.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace atlasgs {

struct ProcessResult {
  int exit_status = 0;  // valid when term_signal == 0
  int term_signal = 0;  // > 0: the process was killed by this signal
  bool Succeeded() const { return term_signal == 0 && exit_status == 0; }
  // "exit status 3" or "killed by signal 9 (Killed)".
  std::string Describe() const;
};

// `name` itself when it contains a '/' and is an executable file; otherwise the first executable
// `name` in the directories of $PATH. std::nullopt when there is none.
std::optional<std::filesystem::path> FindExecutable(const std::string& name);

// Runs `program` (a path, not looked up) with `args` (argv[1..]), stdin from /dev/null, stdout and
// stderr both into `log_path` (created or truncated). `env_defaults` are set in the child's
// environment unless the parent already has them. Blocks until the program ends. Throws an
// Error when the program cannot be started at all.
ProcessResult RunProcess(const std::filesystem::path& program, const std::vector<std::string>& args,
                         const std::filesystem::path& log_path,
                         const std::vector<std::pair<std::string, std::string>>& env_defaults = {});

// The last `n` lines of a text file (fewer if it is shorter; empty if it cannot be read).
std::vector<std::string> LastLines(const std::filesystem::path& path, int n);

}  // namespace atlasgs
