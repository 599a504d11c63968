#include "atlasgs/raster/raster_benchmark.h"

#include <omp.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "atlasgs/raster/kernels/rasterizer.h"
#include "atlasgs/raster/kernels/tile_kernels.h"
#include "atlasgs/raster/render.h"
#include "atlasgs/raster/synthetic_surfels.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/process_memory.h"

namespace atlasgs {
namespace {

double ProcessCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct Timing {
  double wall_ms, cpu_ms;  // medians
};

template <typename F>
Timing Measure(int repeats, F&& run) {
  run();  // warm-up
  std::vector<double> wall, cpu;
  for (int r = 0; r < repeats; ++r) {
    const double c0 = ProcessCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    run();
    wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    cpu.push_back(ProcessCpuMs() - c0);
  }
  auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return {median(wall), median(cpu)};
}

}  // namespace

void RasterBenchmarkOptions::Validate() const {
  ATLASGS_CHECK(width > 0 && height > 0, "bench raster: width and height must be > 0");
  ATLASGS_CHECK(surfels >= 0, "bench raster: surfels must be >= 0");
  ATLASGS_CHECK(threads >= 0, "bench raster: threads must be >= 0");
  ATLASGS_CHECK(repeats > 0, "bench raster: repeats must be > 0");
}

nlohmann::json RasterBenchmarkResult::ToJson() const {
  return {{"width", options.width},
          {"height", options.height},
          {"surfels", options.surfels},
          {"threads", threads},
          {"repeats", options.repeats},
          {"seed", options.seed},
          {"visible_surfels", visible},
          {"tile_pairs", tile_pairs},
          {"pixel_evals_forward", pixel_evals},
          {"pixel_evals_backward", pixel_evals_backward},
          {"forward_ms", forward_ms},
          {"forward_backward_ms", forward_backward_ms},
          {"forward_cpu_ms", forward_cpu_ms},
          {"forward_backward_cpu_ms", forward_backward_cpu_ms},
          {"isa", isa},
          {"torch_forward_ms", torch_forward_ms},
          {"torch_forward_backward_ms", torch_forward_backward_ms},
          {"pairs_per_second", pairs_per_second},
          {"peak_rss_bytes", peak_rss_bytes}};
}

RasterBenchmarkResult RunRasterBenchmark(const RasterBenchmarkOptions& options) {
  options.Validate();
  RasterBenchmarkResult result;
  result.options = options;
  result.threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const Camera camera = RoomCamera(options.width, options.height);
  const SurfelSet set = RoomSurfels(options.surfels, camera, options.seed);
  const int64_t n = set.count, pixels = int64_t(options.width) * options.height;

  // Kernel level, float.
  const auto typed = set.As<float>();
  const auto inputs = typed.View(n);
  const auto cam = ToCameraParams<float>(camera);
  raster_kernels::KernelOptions kopt;
  kopt.num_threads = result.threads;
  std::vector<float> images[7];
  const int channels[7] = {3, 1, 1, 3, 1, 1, 4};
  std::vector<float> dimages[7];
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  for (int c = 0; c < 7; ++c) {
    images[c].resize(pixels * channels[c]);
    dimages[c].resize(pixels * channels[c]);
    for (float& x : dimages[c]) x = unit(rng) * 1e-3f;
  }
  const raster_kernels::ImageOutputs<float> out{images[0].data(), images[1].data(), images[2].data(),
                                                images[3].data(), images[4].data(), images[5].data(),
                                                images[6].data()};
  const raster_kernels::ImageGrads<float> dout{dimages[0].data(), dimages[1].data(), dimages[2].data(),
                                               dimages[3].data(), dimages[4].data(), dimages[5].data(),
                                               dimages[6].data()};
  SurfelSet::Typed<float> grads;
  for (auto* v : {&grads.means, &grads.quats, &grads.colors, &grads.semantics, &grads.scales, &grads.opacities})
    v->resize(4 * n);
  std::vector<float> grad2d(2 * n);
  const raster_kernels::SurfelGrads<float> gout{grads.means.data(),  grads.scales.data(),
                                                grads.quats.data(),  grads.opacities.data(),
                                                grads.colors.data(), grads.semantics.data(),
                                                grad2d.data()};
  std::vector<int32_t> radii(n);
  raster_kernels::TileRasterizer<float> rasterizer;
  const Timing fwd = Measure(options.repeats, [&] { rasterizer.Forward(inputs, cam, kopt, out, radii.data()); });
  const Timing fwd_bwd = Measure(options.repeats, [&] {
    rasterizer.Forward(inputs, cam, kopt, out, radii.data());
    rasterizer.Backward(dout, gout);
  });
  result.forward_ms = fwd.wall_ms;
  result.forward_cpu_ms = fwd.cpu_ms;
  result.forward_backward_ms = fwd_bwd.wall_ms;
  result.forward_backward_cpu_ms = fwd_bwd.cpu_ms;
  result.isa = raster_kernels::BestTileKernels<float>().isa;
  result.visible = rasterizer.forward_stats().visible;
  result.tile_pairs = rasterizer.forward_stats().tile_pairs;
  result.pixel_evals = rasterizer.forward_stats().pixel_evals;
  result.pixel_evals_backward = rasterizer.backward_stats().pixel_evals;
  result.pairs_per_second = result.pixel_evals / (result.forward_ms * 1e-3);

  // Through RenderSurfels (what the trainer calls).
  const int torch_threads = at::get_num_threads();
  at::set_num_threads(result.threads);
  auto tensor = [&](const std::vector<double>& v, std::vector<int64_t> shape) {
    return torch::tensor(v, torch::kFloat64).reshape(shape).to(torch::kFloat32);
  };
  SurfelTensors s{tensor(set.means, {n, 3}), tensor(set.scales, {n, 2}), tensor(set.quats, {n, 4}),
                  tensor(set.opacities, {n}), tensor(set.colors, {n, 3}), tensor(set.semantics, {n, 4})};
  RasterSettings settings;
  settings.num_threads = result.threads;
  {
    torch::NoGradGuard no_grad;
    result.torch_forward_ms = Measure(options.repeats, [&] { RenderSurfels(s, camera, settings); }).wall_ms;
  }
  for (torch::Tensor* t : {&s.means, &s.scales, &s.quats, &s.opacities, &s.colors, &s.semantics})
    t->requires_grad_(true);
  std::vector<torch::Tensor> w;
  for (int c = 0; c < 7; ++c)
    w.push_back(torch::from_blob(dimages[c].data(), {int64_t(dimages[c].size())}, torch::kFloat32));
  result.torch_forward_backward_ms = Measure(options.repeats, [&] {
    RenderOutput o = RenderSurfels(s, camera, settings);
    const torch::Tensor loss = (o.color.reshape(-1) * w[0]).sum() + (o.depth_sum.reshape(-1) * w[1]).sum() +
                               (o.alpha.reshape(-1) * w[2]).sum() + (o.normal.reshape(-1) * w[3]).sum() +
                               (o.median_depth.reshape(-1) * w[4]).sum() +
                               (o.distortion.reshape(-1) * w[5]).sum() + (o.semantics.reshape(-1) * w[6]).sum();
    loss.backward();
  }).wall_ms;
  at::set_num_threads(torch_threads);
  result.peak_rss_bytes = PeakResidentBytes();
  return result;
}

}  // namespace atlasgs
