// `atlasgs bench train`: times real training iterations phase by phase — from a fresh model of a
// scene or from a run's checkpoint, where the surfel count is that of a trained state — and reports
// the median and spread of each phase, the work (surfels, anchors, surfel-pixel pairs) and the peak
// memory. A benchmark, not a test: the figures depend on the machine and on what else runs on it.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace atlasgs {

struct TrainBenchmarkOptions {
  std::filesystem::path scene;            // fresh model of this scene (or the scene of the checkpoint's run)
  std::filesystem::path from_checkpoint;  // a run folder (its latest good checkpoint) or one checkpoint file
  std::string preset = "fast";            // fresh model only: a checkpoint's run brings its own options
  std::string model;                      // "" = the preset's
  std::vector<std::string> settings;      // key=value overrides, applied last
  int warmup = 10;                        // iterations run before timing
  int iterations = 50;                    // timed iterations
  int threads = 0;                        // > 0 overrides num_threads

  void Validate() const;  // throws atlasgs::Error
};

// One phase over the timed iterations, in milliseconds.
struct PhaseTiming {
  std::string name;
  double median = 0, p10 = 0, p90 = 0, mean = 0;
};

struct TrainBenchmarkResult {
  TrainBenchmarkOptions options;
  std::string model;
  int threads = 0;
  int first_iteration = 0, last_iteration = 0;  // the timed ones (1-based)
  int width = 0, height = 0;                   // of the first training view
  // The phases in the order they run, then "other" (what no phase covers) and "iteration" (the whole
  // Trainer::Step).
  std::vector<PhaseTiming> phases;
  double surfels_median = 0, pixel_pairs_median = 0;
  int64_t anchors_at_end = 0;
  int64_t peak_rss_bytes = 0;

  const PhaseTiming& Phase(const std::string& name) const;  // throws if unknown
  nlohmann::json ToJson() const;
};

// Called after every iteration (warm-up ones too) with (done, total).
using BenchmarkProgress = std::function<void(int, int)>;

TrainBenchmarkResult RunTrainBenchmark(const TrainBenchmarkOptions& options, const BenchmarkProgress& progress = {});

}  // namespace atlasgs
