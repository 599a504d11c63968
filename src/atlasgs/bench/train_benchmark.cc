#include "atlasgs/bench/train_benchmark.h"

#include <algorithm>
#include <chrono>
#include <memory>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/checkpoint_store.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/process_memory.h"

namespace atlasgs {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

PhaseTiming Summarise(const std::string& name, const std::vector<double>& v) {
  PhaseTiming p;
  p.name = name;
  p.median = Quantile(v, 0.5);
  p.p10 = Quantile(v, 0.1);
  p.p90 = Quantile(v, 0.9);
  for (double x : v) p.mean += x / v.size();
  return p;
}

// The run folder of a checkpoint file (<run>/checkpoints/ckpt_<it>.pt) or the folder itself.
fs::path RunFolderOf(const fs::path& checkpoint) {
  return fs::is_directory(checkpoint) ? checkpoint : checkpoint.parent_path().parent_path();
}

}  // namespace

void TrainBenchmarkOptions::Validate() const {
  ATLASGS_CHECK(!scene.empty() || !from_checkpoint.empty(), "bench train: give a scene folder or --from-checkpoint");
  ATLASGS_CHECK(warmup >= 0, "bench train: --warmup must be >= 0, got ", warmup);
  ATLASGS_CHECK(iterations >= 1, "bench train: --iterations must be >= 1, got ", iterations);
  ATLASGS_CHECK(threads >= 0, "bench train: --threads must be >= 0, got ", threads);
  if (!from_checkpoint.empty())
    ATLASGS_CHECK(fs::exists(from_checkpoint), from_checkpoint.string(), ": checkpoint or run folder not found");
  if (!scene.empty()) ATLASGS_CHECK(fs::is_directory(scene), scene.string(), ": scene folder not found");
}

const PhaseTiming& TrainBenchmarkResult::Phase(const std::string& name) const {
  for (const PhaseTiming& p : phases)
    if (p.name == name) return p;
  throw Error("no benchmark phase named '" + name + "'");
}

nlohmann::json TrainBenchmarkResult::ToJson() const {
  nlohmann::json j;
  j["scene"] = options.scene.string();
  j["from_checkpoint"] = options.from_checkpoint.string();
  j["model"] = model;
  j["threads"] = threads;
  j["iterations"] = {first_iteration, last_iteration};
  j["image"] = {width, height};
  for (const PhaseTiming& p : phases)
    j["phases_ms"][p.name] = {{"median", p.median}, {"p10", p.p10}, {"p90", p.p90}, {"mean", p.mean}};
  j["phase_order"] = nlohmann::json::array();
  for (const PhaseTiming& p : phases) j["phase_order"].push_back(p.name);
  j["surfels_median"] = surfels_median;
  j["pixel_pairs_median"] = pixel_pairs_median;
  j["anchors_at_end"] = anchors_at_end;
  j["peak_rss_bytes"] = peak_rss_bytes;
  return j;
}

TrainBenchmarkResult RunTrainBenchmark(const TrainBenchmarkOptions& options, const BenchmarkProgress& progress) {
  options.Validate();
  TrainOptions train;
  fs::path scene = options.scene;
  fs::path run_dir;
  if (!options.from_checkpoint.empty()) {
    run_dir = RunFolderOf(options.from_checkpoint);
    const TrainRunOptions config = LoadRunConfig(run_dir);
    train = config.train;
    if (scene.empty()) scene = config.scene;
    ATLASGS_CHECK(fs::is_directory(scene), scene.string(), ": scene folder of run ", run_dir.string(),
                  " not found (pass the scene folder as the first argument)");
  } else {
    train = PresetOptions(options.preset);
  }
  if (!options.model.empty()) train.model = options.model;
  for (const std::string& s : options.settings) ApplySetting(train, s);
  if (options.threads > 0) train.num_threads = options.threads;
  train.Validate();

  DatasetOptions dopt;
  dopt.resolution = train.resolution;
  const Dataset dataset = LoadDataset(scene, dopt);
  Trainer trainer(train, dataset);
  if (run_dir.empty()) {
    trainer.Initialize();
  } else if (fs::is_directory(options.from_checkpoint)) {
    const fs::path used = CheckpointStore(run_dir).LoadNewestGood([&](const fs::path& p) { trainer.LoadCheckpoint(p); });
    LogInfo("bench train: from ", used.string(), " (iteration ", trainer.iteration(), ")");
  } else {
    const std::string problem = CheckpointStore(run_dir).Problem(options.from_checkpoint);
    ATLASGS_CHECK(problem.empty(), options.from_checkpoint.string(), ": ", problem);
    trainer.LoadCheckpoint(options.from_checkpoint);
  }
  const int remaining = train.iterations - trainer.iteration();
  ATLASGS_CHECK(options.warmup + options.iterations <= remaining, "bench train: ", options.warmup, " warm-up + ",
                options.iterations, " timed iterations need more than the ", remaining, " left of the run's ",
                train.iterations, " (at iteration ", trainer.iteration(),
                run_dir.empty() ? "; raise --set iterations=N)" : "; pass an earlier checkpoint file)");

  TrainBenchmarkResult result;
  result.options = options;
  result.model = train.model;
  result.threads = train.num_threads;
  const Camera& first = dataset.frames[trainer.train_views().front()].camera;
  result.width = first.intrinsics.width;
  result.height = first.intrinsics.height;
  std::vector<std::string> names;
  std::vector<std::vector<double>> samples;
  std::vector<double> surfels, pairs;
  const int total = options.warmup + options.iterations;
  for (int i = 0; i < total; ++i) {
    const auto start = Clock::now();
    const StepReport r = trainer.Step();
    const double wall = 1e3 * std::chrono::duration<double>(Clock::now() - start).count();
    if (progress) progress(i + 1, total);
    if (i < options.warmup) continue;
    if (i == options.warmup) result.first_iteration = r.iteration;
    result.last_iteration = r.iteration;
    auto phases = r.timings.Milliseconds();
    double covered = 0;
    for (const auto& [name, ms] : phases) covered += ms;
    phases.push_back({"other", wall - covered});
    phases.push_back({"iteration", wall});
    if (names.empty()) {
      for (const auto& [name, ms] : phases) names.push_back(name);
      samples.resize(names.size());
    }
    for (size_t k = 0; k < phases.size(); ++k) samples[k].push_back(phases[k].second);
    surfels.push_back(static_cast<double>(r.surfels));
    pairs.push_back(static_cast<double>(r.pixel_pairs));
    result.anchors_at_end = r.anchors;
  }
  for (size_t k = 0; k < names.size(); ++k) result.phases.push_back(Summarise(names[k], samples[k]));
  result.surfels_median = Quantile(surfels, 0.5);
  result.pixel_pairs_median = Quantile(pairs, 0.5);
  result.peak_rss_bytes = PeakResidentBytes();
  return result;
}

}  // namespace atlasgs
