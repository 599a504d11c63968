#include "atlasgs/train/training_run.h"

#include <chrono>
#include <fstream>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/checkpoint_store.h"
#include "atlasgs/util/allocator.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/process_memory.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

// Drops the log lines of iterations after `iteration` (those of a killed invocation that the resumed
// run repeats) and a partial last line, so that log.jsonl reads as one run.
void TruncateLog(const fs::path& path, int iteration) {
  std::ifstream in(path);
  if (!in.good()) return;
  std::string kept, line;
  while (std::getline(in, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.contains("iteration") || !j["iteration"].is_number_integer()) continue;
    if (j["iteration"].get<int>() <= iteration) kept += line + "\n";
  }
  in.close();
  WriteTextFileDurable(path, kept);
}

nlohmann::json ReportJson(const StepReport& r, double seconds) {
  nlohmann::json j = {{"iteration", r.iteration}, {"view", r.view},         {"loss", r.loss},
                      {"psnr", r.psnr},           {"surfels", r.surfels},   {"anchors", r.anchors},
                      {"time", seconds},          {"densified", r.densified},
                      {"rss_mb", ResidentBytes() / 1048576.0}};
  j["terms"] = r.terms;
  if (!r.structure.empty()) j["structure"] = r.structure;
  if (!r.skipped.empty()) j["skipped"] = r.skipped;
  j["skipped_steps"] = r.skipped_total;
  j["pixel_pairs"] = r.pixel_pairs;
  j["size"] = {r.width, r.height};
  for (const auto& [name, ms] : r.timings.Milliseconds()) j["timings_ms"][name] = ms;
  return j;
}

}  // namespace

fs::path LatestCheckpoint(const fs::path& run_dir) {
  return CheckpointStore(run_dir).LoadNewestGood([](const fs::path&) {});
}

TrainedRun OpenTrainedRun(const fs::path& run_dir, bool load_priors, const fs::path& scene) {
  TrainedRun run;
  run.config = LoadRunConfig(run_dir);
  if (!scene.empty()) run.config.scene = scene;
  ATLASGS_CHECK(fs::exists(run.config.scene), run.config.scene.string(), ": scene folder of run ", run_dir.string(),
                " not found");
  DatasetOptions dopt;
  dopt.resolution = run.config.train.resolution;
  dopt.load_priors = load_priors;
  run.dataset = std::make_unique<Dataset>(LoadDataset(run.config.scene, dopt));
  run.trainer = std::make_unique<Trainer>(run.config.train, *run.dataset);
  Trainer& trainer = *run.trainer;
  CheckpointStore(run_dir).LoadNewestGood([&](const fs::path& p) { trainer.LoadCheckpoint(p); });
  return run;
}

TrainRunOptions LoadRunConfig(const fs::path& run_dir) {
  const fs::path path = run_dir / "config.json";
  std::ifstream in(path);
  ATLASGS_CHECK(in.good(), path.string(), ": not a run folder (config.json missing)");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ATLASGS_CHECK(!j.is_discarded() && j.is_object() && j.contains("scene") && j["scene"].is_string() &&
                    j.contains("options"),
                path.string(), ": malformed run configuration (needs \"scene\": a path, and \"options\")");
  TrainRunOptions o;
  o.scene = j["scene"].get<std::string>();
  o.run_dir = run_dir;
  ApplyJson(o.train, j["options"], path.string());
  return o;
}

TrainRunResult RunTraining(const TrainRunOptions& options, const std::atomic<bool>* stop,
                           const ProgressCallback& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  TrainOptions train = options.train;
  CheckpointStore store(options.run_dir);
  bool resume = options.resume;
  if (resume) {
    // The run's own configuration wins: a resumed run must be the same run.
    const TrainRunOptions saved = LoadRunConfig(options.run_dir);
    train = saved.train;
    if (store.Candidates().empty()) {
      LogWarning(options.run_dir.string(), ": no checkpoint written yet; starting the run from the beginning");
      resume = false;
    }
  } else {
    ATLASGS_CHECK(store.Candidates().empty(), options.run_dir.string(),
                  ": already holds a run; pass --resume to continue it or choose another folder");
  }
  train.Validate();
  CreateFolders(store.folder());
  store.RemoveLeftovers();

  DatasetOptions dopt;
  dopt.resolution = train.resolution;
  LogInfo("loading ", options.scene.string(), " (resolution factor ", train.resolution, ")");
  const Dataset dataset = LoadDataset(options.scene, dopt);
  Trainer trainer(train, dataset);
  if (resume) {
    const fs::path ckpt = store.LoadNewestGood([&](const fs::path& p) { trainer.LoadCheckpoint(p); });
    LogInfo("resumed from ", ckpt.string(), " at iteration ", trainer.iteration());
    TruncateLog(options.run_dir / "log.jsonl", trainer.iteration());
  } else {
    trainer.Initialize();
    nlohmann::json cfg = {{"scene", fs::absolute(options.scene).string()}, {"options", ToJson(train)}};
    WriteTextFileDurable(options.run_dir / "config.json", cfg.dump(2) + "\n");
    fs::remove(options.run_dir / "log.jsonl");
    LogInfo(dataset.frames.size(), " frames (", trainer.train_views().size(), " train, ", trainer.test_views().size(),
            " test), ", dataset.points.size(), " points -> ", trainer.model().NumPrimitives(), " ",
            trainer.model().Kind() == "2dgs" ? "surfels" : "anchors",
            trainer.anchor_budget() > 0 && trainer.model().Kind() != "2dgs"
                ? StrCat(" (budget ", trainer.anchor_budget(), ", growth.max_anchors)")
                : std::string());
  }
  for (const auto& line : trainer.DescribeLossTerms()) LogInfo("loss ", line);
  // What the rest of the set-up freed (the anchoring's work, the initial cloud's) goes back too.
  const int64_t released = ReleaseFreeHeapMemory();
  LogInfo("memory: ", std::lround(ResidentBytes() / 1e6), " MB resident at the first iteration (",
          std::lround(released / 1e6), " MB freed by the set-up returned), peak ", std::lround(PeakResidentBytes() / 1e6),
          " MB so far");

  std::ofstream log(options.run_dir / "log.jsonl", std::ios::app);
  std::vector<int> checkpoint_its;
  for (double f : train.checkpoints) checkpoint_its.push_back(train.At(f));
  int saved_at = -1;
  auto last_save = std::chrono::steady_clock::now();
  auto save = [&] {
    saved_at = trainer.iteration();
    store.Write(trainer.iteration(), [&](const fs::path& tmp) { trainer.SaveCheckpoint(tmp); });
    store.Prune(checkpoint_its, 2);
    WriteRawStructure(options.run_dir / "structure.txt", trainer.structure().Raw());
    last_save = std::chrono::steady_clock::now();
  };
  auto save_due = [&](int iteration) {
    if (std::find(checkpoint_its.begin(), checkpoint_its.end(), iteration) != checkpoint_its.end()) return true;
    const double minutes = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_save).count() / 60;
    return train.checkpoint_minutes > 0 && minutes >= train.checkpoint_minutes;
  };

  TrainRunResult result;
  const int start_it = trainer.iteration();
  const auto t_loop = std::chrono::steady_clock::now();
  int steps = 0;
  while (!trainer.Done()) {
    if ((stop && stop->load()) || (options.max_steps > 0 && steps >= options.max_steps)) {
      result.stopped_early = true;
      break;
    }
    const StepReport rep = trainer.Step();
    ++steps;
    result.last_psnr = rep.psnr;
    result.surfels = rep.surfels;
    const bool last = trainer.Done();
    if (rep.iteration % train.log_every == 0 || last || rep.iteration == 1 || !rep.structure.empty() ||
        !rep.skipped.empty()) {
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_loop).count();
      const double ips = (trainer.iteration() - start_it) / std::max(elapsed, 1e-9);
      const double eta = (train.iterations - trainer.iteration()) / std::max(ips, 1e-9);
      log << ReportJson(rep, elapsed).dump() << "\n";
      log.flush();
      if (progress) progress(rep, ips, eta);
    }
    if (save_due(rep.iteration)) save();
  }
  if (saved_at != trainer.iteration() && trainer.iteration() > start_it) save();
  result.final_iteration = trainer.iteration();
  result.anchors = trainer.model().NumPrimitives();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return result;
}

}  // namespace atlasgs
