// `atlasgs bench raster`: times the surfel rasterizer (forward, forward + backward) on a
// reproducible box-room scene; not a test.
#include <iomanip>
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/raster/raster_benchmark.h"

namespace atlasgs {
namespace {

struct BenchArgs {
  RasterBenchmarkOptions raster;
  bool json = false;
};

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
  return [args, raster] {
    if (!raster->parsed()) return 2;
    const RasterBenchmarkResult r = RunRasterBenchmark(args->raster);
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
