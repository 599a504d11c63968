#include "atlasgs/train/checkpoint_store.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

fs::path FingerprintPath(const fs::path& checkpoint) { return checkpoint.string() + ".sum"; }

// The iteration of a checkpoint file name, or -1 when it is not one (temporaries included). At most
// nine digits: a damaged `latest` naming ckpt_99999999999.pt threw std::out_of_range from stoi (fuzz).
int IterationOf(const fs::path& file) {
  static const std::regex kName("ckpt_([0-9]{6,9})\\.pt");
  std::smatch m;
  const std::string name = file.filename().string();
  if (!std::regex_match(name, m, kName)) return -1;
  return std::stoi(m[1].str());
}

void RemoveQuietly(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
}

}  // namespace

CheckpointStore::CheckpointStore(fs::path run_dir) : dir_(std::move(run_dir) / "checkpoints") {}

fs::path CheckpointStore::PathFor(int iteration) const {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "ckpt_%06d.pt", iteration);
  return dir_ / buf;
}

fs::path CheckpointStore::Write(int iteration, const std::function<void(const fs::path&)>& write) {
  CreateFolders(dir_);
  const fs::path path = PathFor(iteration);
  const fs::path tmp = TemporaryPathFor(path);
  try {
    write(tmp);
  } catch (...) {
    RemoveQuietly(tmp);
    throw;
  }
  const FileFingerprint f = FingerprintFile(tmp);
  // The fingerprint goes first: a kill between the two renames leaves a fingerprint without its
  // file (ignored) or, when this iteration is rewritten, an old file with a new fingerprint, which
  // verification rejects; `latest` still names the previous checkpoint either way.
  WriteTextFileDurable(FingerprintPath(path), ToString(f) + "\n");
  CommitFile(tmp, path);
  WriteTextFileDurable(dir_ / "latest", path.filename().string() + "\n");
  return path;
}

void CheckpointStore::Prune(const std::vector<int>& keep, int newest) const {
  std::vector<int> its = Iterations();
  const fs::path latest = LatestNamed();
  for (size_t i = 0; i + static_cast<size_t>(std::max(newest, 0)) < its.size(); ++i) {
    if (std::find(keep.begin(), keep.end(), its[i]) != keep.end()) continue;
    const fs::path p = PathFor(its[i]);
    if (p == latest) continue;
    RemoveQuietly(p);
    RemoveQuietly(FingerprintPath(p));
  }
}

void CheckpointStore::RemoveLeftovers() const {
  if (!fs::is_directory(dir_)) return;
  for (const auto& e : fs::directory_iterator(dir_)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) RemoveQuietly(e.path());
  }
}

std::vector<int> CheckpointStore::Iterations() const {
  std::vector<int> its;
  if (!fs::is_directory(dir_)) return its;
  for (const auto& e : fs::directory_iterator(dir_)) {
    const int it = IterationOf(e.path());
    if (it >= 0 && e.is_regular_file()) its.push_back(it);
  }
  std::sort(its.begin(), its.end());
  return its;
}

fs::path CheckpointStore::LatestNamed() const {
  std::ifstream in(dir_ / "latest");
  std::string name;
  if (!(in >> name) || IterationOf(name) < 0) return {};
  return dir_ / name;
}

std::vector<fs::path> CheckpointStore::Candidates() const {
  std::vector<fs::path> out;
  const fs::path latest = LatestNamed();
  if (!latest.empty() && fs::exists(latest)) out.push_back(latest);
  const std::vector<int> its = Iterations();
  for (auto it = its.rbegin(); it != its.rend(); ++it) {
    const fs::path p = PathFor(*it);
    if (p != latest) out.push_back(p);
  }
  return out;
}

std::string CheckpointStore::Problem(const fs::path& checkpoint) const {
  if (!fs::is_regular_file(checkpoint)) return "missing";
  std::ifstream in(FingerprintPath(checkpoint));
  if (!in.good()) {
    return checkpoint == LatestNamed() ? "" : "no fingerprint file (an unfinished write)";
  }
  std::stringstream text;
  text << in.rdbuf();
  FileFingerprint expected;
  if (!ParseFingerprint(text.str(), &expected)) return "unreadable fingerprint file";
  const FileFingerprint actual = FingerprintFile(checkpoint);
  if (actual.bytes != expected.bytes) {
    return StrCat(actual.bytes, " bytes where ", expected.bytes, " were written (truncated or extended)");
  }
  if (!(actual == expected)) return "contents differ from the fingerprint written with it (damaged)";
  return "";
}

fs::path CheckpointStore::LoadNewestGood(const std::function<void(const fs::path&)>& load) const {
  const std::vector<fs::path> candidates = Candidates();
  ATLASGS_CHECK(!candidates.empty(), (dir_ / "latest").string(), ": no checkpoint in this run folder");
  for (const fs::path& p : candidates) {
    std::string problem = Problem(p);
    if (problem.empty()) {
      try {
        load(p);
        if (!fs::exists(FingerprintPath(p))) {
          LogWarning(p.string(), ": written without a fingerprint (an older atlasgs); not verified");
        }
        return p;
      } catch (const std::exception& e) {
        problem = e.what();
      }
    }
    LogWarning(p.string(), ": skipped, ", problem, "; trying the previous checkpoint");
  }
  throw Error(StrCat(dir_.string(), ": none of the ", candidates.size(), " checkpoints is readable"));
}

void WriteCheckpointFingerprint(const fs::path& checkpoint) {
  WriteTextFileDurable(FingerprintPath(checkpoint), ToString(FingerprintFile(checkpoint)) + "\n");
}

}  // namespace atlasgs
