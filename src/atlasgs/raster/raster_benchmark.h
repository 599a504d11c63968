// Timing of the surfel rasterizer on a reproducible box-room scene (`atlasgs bench raster`).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace atlasgs {

struct RasterBenchmarkOptions {
  int width = 320, height = 240;
  int64_t surfels = 100000;
  int threads = 0;   // 0: OpenMP default
  int repeats = 15;  // timed runs per measurement (after one warm-up run)
  uint64_t seed = 1;
  void Validate() const;
};

struct RasterBenchmarkResult {
  RasterBenchmarkOptions options;
  int threads = 0;              // threads actually used
  int64_t visible = 0;          // surfels with a non-empty support
  int64_t tile_pairs = 0;       // (surfel, tile) pairs binned
  int64_t pixel_evals = 0;      // (surfel, pixel) pairs evaluated by the forward
  int64_t pixel_evals_backward = 0;
  // Median wall-clock milliseconds: kernel level (float, plain arrays) and through RenderSurfels
  // (tensors + autograd; the loss is a weighted sum of every output channel).
  double forward_ms = 0, forward_backward_ms = 0;
  double torch_forward_ms = 0, torch_forward_backward_ms = 0;
  // Median process CPU time (all threads) of the kernel-level runs: robust to other load on the
  // machine (with 1 thread it is the wall time an idle machine would give).
  double forward_cpu_ms = 0, forward_backward_cpu_ms = 0;
  std::string isa;  // tile-kernel instruction set used
  double pairs_per_second = 0;  // pixel_evals / forward time
  int64_t peak_rss_bytes = 0;   // VmHWM of the process
  nlohmann::json ToJson() const;
};

RasterBenchmarkResult RunRasterBenchmark(const RasterBenchmarkOptions& options);

}  // namespace atlasgs
