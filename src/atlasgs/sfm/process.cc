#include "atlasgs/sfm/process.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

extern char** environ;

namespace atlasgs {
namespace fs = std::filesystem;

std::string ProcessResult::Describe() const {
  if (term_signal > 0) return StrCat("killed by signal ", term_signal, " (", strsignal(term_signal), ")");
  return StrCat("exit status ", exit_status);
}

namespace {
bool IsExecutableFile(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && access(path.c_str(), X_OK) == 0;
}
}  // namespace

std::optional<fs::path> FindExecutable(const std::string& name) {
  if (name.empty()) return std::nullopt;
  if (name.find('/') != std::string::npos) {
    if (IsExecutableFile(name)) return fs::path(name);
    return std::nullopt;
  }
  const char* path_env = std::getenv("PATH");
  std::stringstream dirs(path_env ? path_env : "/usr/local/bin:/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / name;
    if (IsExecutableFile(candidate)) return candidate;
  }
  return std::nullopt;
}

ProcessResult RunProcess(const fs::path& program, const std::vector<std::string>& args, const fs::path& log_path,
                         const std::vector<std::pair<std::string, std::string>>& env_defaults) {
  if (log_path.has_parent_path()) CreateFolders(log_path.parent_path());
  // argv and envp must outlive posix_spawn; the strings own the bytes.
  std::vector<std::string> argv_strings;
  argv_strings.push_back(program.string());
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_strings) argv.push_back(s.data());
  argv.push_back(nullptr);

  std::vector<std::string> env_strings;
  for (char** e = environ; e && *e; ++e) env_strings.emplace_back(*e);
  for (const auto& [key, value] : env_defaults) {
    if (std::getenv(key.c_str()) == nullptr) env_strings.push_back(key + "=" + value);
  }
  std::vector<char*> envp;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  ATLASGS_CHECK(rc == 0, program.string(), ": cannot start (", std::strerror(rc), "; log ", log_path.string(), ")");

  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    ATLASGS_CHECK(errno == EINTR, program.string(), ": waitpid failed: ", std::strerror(errno));
  }
  ProcessResult result;
  if (WIFSIGNALED(status)) {
    result.term_signal = WTERMSIG(status);
  } else {
    result.exit_status = WEXITSTATUS(status);
  }
  return result;
}

std::vector<std::string> LastLines(const fs::path& path, int n) {
  std::ifstream in(path, std::ios::binary);
  if (!in || n <= 0) return {};
  // Only the tail is read: a COLMAP log can be megabytes.
  constexpr std::streamoff kTailBytes = 64 * 1024;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(size > kTailBytes ? size - kTailBytes : 0);
  std::string tail((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> lines;
  std::stringstream s(tail);
  std::string line;
  while (std::getline(s, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  if (size > kTailBytes && !lines.empty()) lines.erase(lines.begin());  // a partial first line
  while (!lines.empty() && lines.back().empty()) lines.pop_back();
  if (static_cast<int>(lines.size()) > n) lines.erase(lines.begin(), lines.end() - n);
  return lines;
}

}  // namespace atlasgs
