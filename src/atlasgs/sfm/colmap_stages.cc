#include "atlasgs/sfm/colmap_stages.h"

#include <chrono>
#include <fstream>
#include <sstream>

#include "atlasgs/sfm/process.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

constexpr int kLogLinesInErrors = 15;
// Debian's COLMAP 3.8 links Qt. With use_gpu 0 (always passed) no stage starts Qt or OpenGL, and the
// stages run without a display. Were Qt started, without a display its default xcb platform aborts
// the process (SIGABRT); the offscreen platform avoids that (OpenGL SIFT would still fail headless).
const std::vector<std::pair<std::string, std::string>> kHeadlessEnv = {{"QT_QPA_PLATFORM", "offscreen"}};

}  // namespace

std::filesystem::path FindColmap(const std::string& name) {
  const auto colmap = FindExecutable(name);
  ATLASGS_CHECK(colmap, "sfm: COLMAP executable '", name,
                "' not found on PATH; install it with ./run setup (Debian package colmap)");
  return *colmap;
}

std::string ColmapNumber(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

std::filesystem::path FreshDatabase(const std::filesystem::path& work_dir) {
  const std::filesystem::path db = work_dir / "database.db";
  for (const char* suffix : {"", "-shm", "-wal"}) std::filesystem::remove(db.string() + suffix);
  return db;
}

void WriteImageList(const std::filesystem::path& path, const std::vector<std::string>& names) {
  std::ofstream out(path);
  for (const auto& n : names) out << n << "\n";
  ATLASGS_CHECK(out.good(), path.string(), ": cannot write");
}

std::vector<std::string> SiftExtractionArgs(const ColmapRunOptions& options) {
  return {"--SiftExtraction.use_gpu", "0", "--SiftExtraction.num_threads", std::to_string(options.num_threads),
          "--SiftExtraction.max_image_size", std::to_string(options.max_image_size),
          "--SiftExtraction.max_num_features", std::to_string(options.max_num_features)};
}

void ColmapStageRunner::Match(const std::filesystem::path& database, const ColmapRunOptions& options) {
  std::vector<std::string> args = {"--database_path", database.string(), "--SiftMatching.use_gpu", "0",
                                   "--SiftMatching.num_threads", std::to_string(options.num_threads)};
  if (options.matcher == SfmMatcher::kSequential)
    args.insert(args.end(), {"--SequentialMatching.overlap", std::to_string(options.sequential_overlap)});
  const std::string matcher = StrCat(ToString(options.matcher), "_matcher");
  Colmap(matcher, matcher, args);
}

double ColmapStageRunner::Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

ProcessResult ColmapStageRunner::Run(const std::string& stage, const std::string& command,
                                     std::vector<std::string> args) {
  // glog to stderr, i.e. into the log: otherwise COLMAP leaves colmap.*.INFO files in /tmp.
  args.insert(args.begin(), {command, "--log_to_stderr", "1"});
  // A failed stage is reported as started only.
  Report(stage, false, 0);
  const double t0 = Now();
  const ProcessResult result = RunProcess(colmap_, args, LogOf(stage), kHeadlessEnv);
  if (result.Succeeded()) Report(stage, true, SecondsSince(t0));
  return result;
}

std::string ColmapStageRunner::FailureMessage(const std::string& stage, const std::string& command,
                                              const ProcessResult& result) const {
  const std::filesystem::path log = LogOf(stage);
  std::string message = StrCat("sfm: COLMAP stage '", stage, "' (colmap ", command, ") failed with ", result.Describe(),
                               "; log ", log.string(), ", last lines:");
  for (const auto& line : LastLines(log, kLogLinesInErrors)) message += "\n  " + line;
  return message;
}

void ColmapStageRunner::Colmap(const std::string& stage, const std::string& command, std::vector<std::string> args) {
  const ProcessResult result = Run(stage, command, std::move(args));
  if (!result.Succeeded()) throw Error(FailureMessage(stage, command, result));
}

}  // namespace atlasgs
