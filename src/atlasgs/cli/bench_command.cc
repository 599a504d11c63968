// `atlasgs bench raster`: times the surfel rasterizer (forward, forward + backward) on a
// reproducible box-room scene; `atlasgs bench train`: times training iterations phase by phase.
// Benchmarks, not tests.
#include <unistd.h>

#include <iomanip>
#include <iostream>

#include "atlasgs/bench/train_benchmark.h"
#include "atlasgs/cli/command.h"
#include "atlasgs/raster/raster_benchmark.h"

namespace atlasgs {
namespace {

struct BenchArgs {
  RasterBenchmarkOptions raster;
  TrainBenchmarkOptions train;
  std::string scene, checkpoint;
  bool json = false;
};

void PrintText(const TrainBenchmarkResult& r) {
  std::cout << std::fixed << std::setprecision(1);
  std::cout << "train benchmark: " << r.model << " model, " << r.width << "x" << r.height << ", " << r.threads
            << " thread(s) (0: all cores), iterations " << r.first_iteration << "-" << r.last_iteration << " ("
            << r.options.warmup << " warm-up before)\n";
  std::cout << "  phase                 median ms     p10     p90    mean\n";
  for (const PhaseTiming& p : r.phases)
    std::cout << "  " << std::left << std::setw(20) << p.name << std::right << std::setw(10) << p.median
              << std::setw(8) << p.p10 << std::setw(8) << p.p90 << std::setw(8) << p.mean << "\n";
  std::cout << "  surfels " << std::setprecision(0) << r.surfels_median << " (median), anchors " << r.anchors_at_end
            << " (at the end), surfel-pixel pairs " << r.pixel_pairs_median << " (median, forward)\n";
  std::cout << "  peak memory (VmHWM) " << std::setprecision(1) << r.peak_rss_bytes / 1048576.0 << " MiB\n";
}

void PrintText(const RasterBenchmarkResult& r) {
  const auto& o = r.options;
  std::cout << std::fixed << std::setprecision(2);
  std::cout << "raster benchmark: " << o.width << "x" << o.height << ", " << o.surfels << " surfels ("
            << r.visible << " visible, " << r.tile_pairs << " surfel-tile pairs), " << r.threads
            << " thread(s), " << r.isa << " kernels, median of " << o.repeats << "\n";
  std::cout << "  kernel forward            " << std::setw(8) << r.forward_ms << " ms   (CPU time "
            << r.forward_cpu_ms << " ms)\n";
  std::cout << "  kernel forward+backward   " << std::setw(8) << r.forward_backward_ms << " ms   (CPU time "
            << r.forward_backward_cpu_ms << " ms)\n";
  std::cout << "  RenderSurfels forward     " << std::setw(8) << r.torch_forward_ms << " ms\n";
  std::cout << "  RenderSurfels fwd+bwd     " << std::setw(8) << r.torch_forward_backward_ms << " ms\n";
  std::cout << "  surfel-pixel pairs        " << r.pixel_evals << " forward, " << r.pixel_evals_backward
            << " backward; " << std::setprecision(1) << r.pairs_per_second / 1e6 << " M pairs/s forward\n";
  std::cout << "  peak memory (VmHWM)       " << std::setprecision(1) << r.peak_rss_bytes / 1048576.0 << " MiB\n";
}

CommandRunner Setup(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks (timings, not tests)");
  bench->require_subcommand(1);
  CLI::App* raster = bench->add_subcommand("raster", "Time the CPU surfel rasterizer on a synthetic room");
  auto& o = args->raster;
  raster->add_option("--width", o.width, "Image width")->capture_default_str();
  raster->add_option("--height", o.height, "Image height")->capture_default_str();
  raster->add_option("--surfels", o.surfels, "Number of surfels")->capture_default_str();
  raster->add_option("--threads", o.threads, "Threads (0: OpenMP default)")->capture_default_str();
  raster->add_option("--repeats", o.repeats, "Timed runs per measurement")->capture_default_str();
  raster->add_option("--seed", o.seed, "Scene seed")->capture_default_str();
  raster->add_flag("--json", args->json, "Print machine-readable JSON");

  CLI::App* train = bench->add_subcommand("train", "Time training iterations phase by phase");
  auto& t = args->train;
  train->add_option("scene", args->scene, "Dataset folder (with --from-checkpoint: overrides the run's)");
  train->add_option("--from-checkpoint", args->checkpoint,
                    "A run folder (its latest checkpoint) or a checkpoint file (RUN/checkpoints/ckpt_N.pt)");
  train->add_option("--preset", t.preset, "paper | fast | test (fresh model only)")->capture_default_str();
  train->add_option("--model", t.model, "atlasgs | 2dgs");
  train->add_option("--set", t.settings, "Override one option: key=value (repeatable)");
  train->add_option("--warmup", t.warmup, "Iterations before timing")->capture_default_str();
  train->add_option("--iterations", t.iterations, "Timed iterations")->capture_default_str();
  train->add_option("--threads", t.threads, "Threads (0: the options' num_threads)")->capture_default_str();
  train->add_flag("--json", args->json, "Print machine-readable JSON");
  return [args, raster, train] {
    if (raster->parsed()) {
      const RasterBenchmarkResult r = RunRasterBenchmark(args->raster);
      if (args->json)
        std::cout << r.ToJson().dump(2) << std::endl;
      else
        PrintText(r);
      return 0;
    }
    if (!train->parsed()) return 2;
    args->train.scene = args->scene;
    args->train.from_checkpoint = args->checkpoint;
    const bool tty = isatty(STDERR_FILENO);
    const TrainBenchmarkResult r = RunTrainBenchmark(args->train, [&](int done, int total) {
      if (tty) std::cerr << "\rbench train: iteration " << done << "/" << total << std::flush;
      if (tty && done == total) std::cerr << "\n";
    });
    if (args->json)
      std::cout << r.ToJson().dump(2) << std::endl;
    else
      PrintText(r);
    return 0;
  };
}
const CommandRegistration kRegistration{"bench", &Setup};
}  // namespace
}  // namespace atlasgs
