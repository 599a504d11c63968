// The checkpoints of a run folder: checkpoints/ckpt_<iteration>.pt, each beside a fingerprint file
// ckpt_<iteration>.pt.sum (FNV-1a 64 and size of the complete file), and checkpoints/latest naming the
// newest. A checkpoint is written durably (temporary name, fsync, rename) and its fingerprint after
// it, then `latest`: a kill at any moment leaves the previous checkpoint intact and named. Reading
// verifies the fingerprint and falls back to the newest good checkpoint, with a warning, when the
// latest is damaged.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace atlasgs {

class CheckpointStore {
 public:
  explicit CheckpointStore(std::filesystem::path run_dir);

  const std::filesystem::path& folder() const { return dir_; }
  std::filesystem::path PathFor(int iteration) const;

  // Writes the checkpoint of `iteration` through `write(temporary_path)` and makes it the latest.
  std::filesystem::path Write(int iteration, const std::function<void(const std::filesystem::path&)>& write);
  // Deletes the checkpoints that are neither in `keep` nor among the `newest` most recent ones.
  void Prune(const std::vector<int>& keep, int newest) const;
  // Deletes the temporary files a killed write left behind.
  void RemoveLeftovers() const;

  // The iterations of complete checkpoint files, ascending.
  std::vector<int> Iterations() const;
  // Newest first: the one `latest` names, then the other files by descending iteration.
  std::vector<std::filesystem::path> Candidates() const;
  // "" when `checkpoint` is complete and matches its fingerprint, otherwise why not. A checkpoint
  // without a fingerprint file is accepted only where `latest` names it (runs of older versions).
  std::string Problem(const std::filesystem::path& checkpoint) const;

  // Calls `load` on the newest good checkpoint and returns its path; a damaged one (bad fingerprint,
  // or `load` throws) is skipped with a warning naming it and why. Throws naming the folder when no
  // checkpoint is good.
  std::filesystem::path LoadNewestGood(const std::function<void(const std::filesystem::path&)>& load) const;

 private:
  std::filesystem::path LatestNamed() const;  // empty when there is no readable `latest`
  std::filesystem::path dir_;
};

// (Re)writes the fingerprint file of a checkpoint that was changed outside a store (tests, tools).
void WriteCheckpointFingerprint(const std::filesystem::path& checkpoint);

}  // namespace atlasgs
