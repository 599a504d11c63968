// A training run on disk: the run folder holds config.json (effective options + scene), log.jsonl
// (one JSON object per logged iteration), checkpoints/ckpt_<iter>.pt written atomically, and
// checkpoints/latest naming the newest. Resuming continues bit for bit from the latest checkpoint.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>

#include "atlasgs/train/trainer.h"

namespace atlasgs {

struct TrainRunOptions {
  std::filesystem::path scene;
  std::filesystem::path run_dir;
  TrainOptions train;
  bool resume = false;
  // Stops after this many iterations of this invocation (0 = no limit); a checkpoint is written.
  int max_steps = 0;
};

struct TrainRunResult {
  int final_iteration = 0;
  bool stopped_early = false;  // interrupted or max_steps
  double seconds = 0;
  double last_psnr = 0;
  int64_t anchors = 0, surfels = 0;
};

// Progress callback: each logged step (every options.log_every and the last).
using ProgressCallback = std::function<void(const StepReport&, double iterations_per_second, double eta_seconds)>;

TrainRunResult RunTraining(const TrainRunOptions& options, const std::atomic<bool>* stop,
                           const ProgressCallback& progress);

// The options a run folder was trained with (config.json).
TrainRunOptions LoadRunConfig(const std::filesystem::path& run_dir);
std::filesystem::path LatestCheckpoint(const std::filesystem::path& run_dir);

// A trained run opened for inference (render, mesh, report, diagnostics): its config, its dataset
// at the run's resolution, and a trainer restored from the latest checkpoint.
struct TrainedRun {
  TrainRunOptions config;
  std::unique_ptr<Dataset> dataset;  // heap-allocated: the trainer keeps a reference to it
  std::unique_ptr<Trainer> trainer;
};
// `scene` overrides the scene folder recorded in config.json (empty: the recorded one);
// load_priors = false reads images and cameras only.
TrainedRun OpenTrainedRun(const std::filesystem::path& run_dir, bool load_priors = true,
                          const std::filesystem::path& scene = {});

}  // namespace atlasgs
