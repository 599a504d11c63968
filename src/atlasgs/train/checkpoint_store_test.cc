#include "atlasgs/train/checkpoint_store.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

void WriteBytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A store with checkpoints whose contents name their iteration.
CheckpointStore StoreWith(const fs::path& run, const std::vector<int>& iterations) {
  CheckpointStore store(run);
  for (int it : iterations) {
    store.Write(it, [&](const fs::path& tmp) { WriteBytes(tmp, "state of iteration " + std::to_string(it)); });
  }
  return store;
}

// Loads the newest good checkpoint and returns what the loader saw.
std::string LoadedContents(const CheckpointStore& store) {
  std::string seen;
  store.LoadNewestGood([&](const fs::path& p) { seen = ReadAll(p); });
  return seen;
}

TEST(CheckpointStore, LatestIsTheNewestWrittenAndTemporariesAreNotCheckpoints) {
  const fs::path run = MakeTestDir();
  CheckpointStore store = StoreWith(run, {10, 20, 30});
  EXPECT_EQ(ReadAll(run / "checkpoints" / "latest"), "ckpt_000030.pt\n");
  EXPECT_EQ(store.Iterations(), (std::vector<int>{10, 20, 30}));
  // A write killed before its rename leaves a temporary, which is never a candidate and is cleaned.
  WriteBytes(run / "checkpoints" / "ckpt_000040.pt.tmp", "partial");
  EXPECT_EQ(store.Candidates().front(), store.PathFor(30));
  EXPECT_EQ(store.Candidates().size(), 3u);
  store.RemoveLeftovers();
  EXPECT_FALSE(fs::exists(run / "checkpoints" / "ckpt_000040.pt.tmp"));
  EXPECT_EQ(LoadedContents(store), "state of iteration 30");
}

// A `latest` naming an iteration beyond int (the checkpoint fuzz harness's finding) is not a
// checkpoint name: the newest checkpoint on disk is loaded instead.
TEST(CheckpointStore, LatestNamingAnIterationBeyondIntIsIgnored) {
  const fs::path run = MakeTestDir();
  CheckpointStore store = StoreWith(run, {10, 20});
  WriteBytes(run / "checkpoints" / "latest", "ckpt_99999999999.pt\n");
  WriteBytes(run / "checkpoints" / "ckpt_99999999999.pt", "not ours");
  EXPECT_EQ(store.Iterations(), (std::vector<int>{10, 20}));
  EXPECT_EQ(store.Candidates().front(), store.PathFor(20));
  EXPECT_EQ(LoadedContents(store), "state of iteration 20");
}

TEST(CheckpointStore, DamagedLatestFallsBackToThePreviousGoodOne) {
  const fs::path run = MakeTestDir();
  CheckpointStore store = StoreWith(run, {10, 20, 30});
  // One flipped byte in the newest, a truncated second newest: the oldest is loaded.
  std::string bytes = ReadAll(store.PathFor(30));
  bytes[3] ^= 0x20;
  WriteBytes(store.PathFor(30), bytes);
  bytes = ReadAll(store.PathFor(20));
  WriteBytes(store.PathFor(20), bytes.substr(0, bytes.size() / 2));
  EXPECT_NE(store.Problem(store.PathFor(30)).find("damaged"), std::string::npos) << store.Problem(store.PathFor(30));
  EXPECT_NE(store.Problem(store.PathFor(20)).find("truncated"), std::string::npos) << store.Problem(store.PathFor(20));
  EXPECT_EQ(store.Problem(store.PathFor(10)), "");
  EXPECT_EQ(LoadedContents(store), "state of iteration 10");
}

TEST(CheckpointStore, ALoaderThatRejectsAFileFallsBackAndNoGoodOneIsAnError) {
  const fs::path run = MakeTestDir();
  CheckpointStore store = StoreWith(run, {10, 20});
  std::vector<fs::path> tried;
  const fs::path loaded = store.LoadNewestGood([&](const fs::path& p) {
    tried.push_back(p);
    if (p == store.PathFor(20)) throw Error("not a readable atlasgs checkpoint");
  });
  EXPECT_EQ(loaded, store.PathFor(10));
  EXPECT_EQ(tried, (std::vector<fs::path>{store.PathFor(20), store.PathFor(10)}));
  try {
    store.LoadNewestGood([](const fs::path&) { throw Error("unreadable"); });
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(store.folder().string()), std::string::npos) << e.what();
  }
  const CheckpointStore empty(run / "other");
  EXPECT_THROW(LoadedContents(empty), Error);
}

TEST(CheckpointStore, OnlyTheLatestMayLackAFingerprint) {
  const fs::path run = MakeTestDir();
  CheckpointStore store = StoreWith(run, {10, 20});
  // A file renamed into place whose fingerprint never got written is an unfinished write...
  WriteBytes(store.PathFor(30), "state of iteration 30");
  EXPECT_NE(store.Problem(store.PathFor(30)), "");
  EXPECT_EQ(LoadedContents(store), "state of iteration 20");
  // ...but a run of an older version (no fingerprints at all) still loads its latest.
  fs::remove(store.PathFor(20).string() + ".sum");
  EXPECT_EQ(store.Problem(store.PathFor(20)), "");
  EXPECT_EQ(LoadedContents(store), "state of iteration 20");
  // A rewritten file gets its fingerprint back.
  WriteBytes(store.PathFor(10), "changed by a tool");
  EXPECT_NE(store.Problem(store.PathFor(10)), "");
  WriteCheckpointFingerprint(store.PathFor(10));
  EXPECT_EQ(store.Problem(store.PathFor(10)), "");
}

TEST(CheckpointStore, PruneKeepsTheScheduledOnesAndTheTwoNewest) {
  const fs::path run = MakeTestDir();
  CheckpointStore store = StoreWith(run, {5, 10, 15, 20, 25, 30});
  store.Prune({10, 15}, 2);
  EXPECT_EQ(store.Iterations(), (std::vector<int>{10, 15, 25, 30}));
  EXPECT_FALSE(fs::exists(store.PathFor(5).string() + ".sum"));
  EXPECT_EQ(LoadedContents(store), "state of iteration 30");
}

}  // namespace
}  // namespace atlasgs
