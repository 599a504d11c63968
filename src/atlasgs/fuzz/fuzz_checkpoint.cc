// libFuzzer harness: a run's checkpoints folder as --resume finds it, framed as parts: a checkpoint
// file, its fingerprint file (ckpt_<it>.pt.sum) and `latest`. The store must name what is wrong
// (Problem) and either hand a checkpoint whose bytes match its fingerprint to the loader or throw
// naming the folder; the bytes reach torch's reader only after that match (train/checkpoint_store.h).
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/train/checkpoint_store.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path run = atlasgs::fuzz::ScratchDir() / "run";
  const std::filesystem::path dir = run / "checkpoints";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto parts = atlasgs::fuzz::SplitParts(data, size, 3);
  atlasgs::fuzz::WriteBytes(dir / "ckpt_100.pt", parts[0]);
  if (!parts[1].empty()) atlasgs::fuzz::WriteBytes(dir / "ckpt_100.pt.sum", parts[1]);
  if (!parts[2].empty()) atlasgs::fuzz::WriteBytes(dir / "latest", parts[2]);
  try {
    const atlasgs::CheckpointStore store(run);
    for (const auto& c : store.Candidates()) (void)store.Problem(c);
    store.LoadNewestGood([&](const std::filesystem::path& p) {
      // Only a checkpoint that matches its fingerprint (or an old run's unfingerprinted latest) comes here.
      const atlasgs::FileFingerprint f = atlasgs::FingerprintFile(p);
      if (std::filesystem::exists(p.string() + ".sum")) {
        atlasgs::FileFingerprint expected;
        std::ifstream in(p.string() + ".sum");
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        if (!atlasgs::ParseFingerprint(text, &expected) || !(expected == f)) __builtin_trap();
      }
    });
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
