// Running COLMAP's stages for the sfm module (internal): one log per stage under <work>/logs/,
// progress reported when a stage starts and ends, and a failure turned into an error that names
// the stage, its exit status and the end of its log.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/sfm/colmap_triangulation.h"
#include "atlasgs/sfm/process.h"

namespace atlasgs {

// The COLMAP executable (a name on $PATH or a path); an error asking for ./run setup when missing.
std::filesystem::path FindColmap(const std::string& name);

// A number as COLMAP reads it back exactly (17 significant digits).
std::string ColmapNumber(double v);

// <work_dir>/database.db with any old one (and its -shm/-wal files) removed: a database that already
// holds the images would make feature_extractor skip them.
std::filesystem::path FreshDatabase(const std::filesystem::path& work_dir);
// COLMAP's image list: one name per line.
void WriteImageList(const std::filesystem::path& path, const std::vector<std::string>& names);
// The SIFT options every feature_extractor run takes: CPU, the threads, the image size and feature caps.
std::vector<std::string> SiftExtractionArgs(const ColmapRunOptions& options);

class ColmapStageRunner {
 public:
  ColmapStageRunner(std::filesystem::path colmap, std::filesystem::path log_dir, const SfmProgressCallback& progress)
      : colmap_(std::move(colmap)), log_dir_(std::move(log_dir)), progress_(progress) {}

  // Runs `colmap <command> <args>` headless; `stage` names the log (<log_dir>/<stage>.log). Throws
  // when the stage fails.
  void Colmap(const std::string& stage, const std::string& command, std::vector<std::string> args);
  // The same, returning how it ended instead of throwing (for a failure the caller explains better);
  // only a stage that succeeded is reported as finished.
  ProcessResult Run(const std::string& stage, const std::string& command, std::vector<std::string> args);
  // The error of a failed stage: its name, the exit status, the log's path and its last lines.
  std::string FailureMessage(const std::string& stage, const std::string& command, const ProcessResult& result) const;
  // Reports `stage` around f() (for work done here between COLMAP's stages).
  template <typename F>
  void Timed(const std::string& stage, F&& f) {
    Report(stage, false, 0);
    const auto t0 = Now();
    f();
    Report(stage, true, SecondsSince(t0));
  }
  std::filesystem::path LogOf(const std::string& stage) const { return log_dir_ / (stage + ".log"); }
  // Matching and geometric verification of `database` with options.matcher (stage "<matcher>_matcher").
  void Match(const std::filesystem::path& database, const ColmapRunOptions& options);

 private:
  static double Now();
  static double SecondsSince(double t0) { return Now() - t0; }
  void Report(const std::string& stage, bool finished, double seconds) const {
    if (progress_) progress_({stage, finished, seconds});
  }
  std::filesystem::path colmap_;
  std::filesystem::path log_dir_;
  const SfmProgressCallback& progress_;
};

}  // namespace atlasgs
