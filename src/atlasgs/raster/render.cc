#include "atlasgs/raster/render.h"

#include <cmath>
#include <map>
#include <mutex>
#include <utility>

#include "atlasgs/raster/kernels/rasterizer.h"
#include "atlasgs/raster/synthetic_surfels.h"
#include "atlasgs/util/error.h"

namespace atlasgs {

void RasterSettings::Validate() const {
  for (double b : background) ATLASGS_CHECK(std::isfinite(b), "RasterSettings: background must be finite");
  ATLASGS_CHECK(near_plane > 0, "RasterSettings: near_plane must be > 0, got ", near_plane);
  ATLASGS_CHECK(far_plane > near_plane, "RasterSettings: far_plane (", far_plane,
                ") must be > near_plane (", near_plane, ")");
  ATLASGS_CHECK(alpha_min > 0 && alpha_min < alpha_max && alpha_max < 1,
                "RasterSettings: need 0 < alpha_min < alpha_max < 1, got ", alpha_min, ", ", alpha_max);
  ATLASGS_CHECK(min_transmittance > 0 && min_transmittance < 1,
                "RasterSettings: min_transmittance must be in (0, 1), got ", min_transmittance);
  ATLASGS_CHECK(num_threads >= 0, "RasterSettings: num_threads must be >= 0, got ", num_threads);
  ATLASGS_CHECK(!backend.empty(), "RasterSettings: backend must be named");
}

namespace {

using raster_kernels::KernelOptions;
using raster_kernels::TileRasterizer;

KernelOptions ToKernelOptions(const RasterSettings& s) {
  KernelOptions o;
  o.near_plane = s.near_plane;
  o.far_plane = s.far_plane;
  o.alpha_max = s.alpha_max;
  o.alpha_min = s.alpha_min;
  o.min_transmittance = s.min_transmittance;
  o.tight_bbox = s.tight_bbox;
  o.low_pass_filter = s.low_pass_filter;
  o.low_pass_depth = s.low_pass_depth;
  o.detach_semantics = s.detach_semantics;
  o.num_threads = s.num_threads;
  return o;
}

// Rasterizers keep their work buffers; re-using them across renders avoids ~100 MB of fresh,
// page-faulting allocations per call at 1e5 surfels.
template <typename S>
class RasterizerPool {
 public:
  static RasterizerPool& Get() {
    static RasterizerPool pool;
    return pool;
  }
  std::unique_ptr<TileRasterizer<S>> Acquire() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.empty()) return std::make_unique<TileRasterizer<S>>();
    auto r = std::move(free_.back());
    free_.pop_back();
    return r;
  }
  void Release(std::unique_ptr<TileRasterizer<S>> r) {
    if (!r) return;
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.size() < kMaxFree) free_.push_back(std::move(r));
  }

 private:
  static constexpr size_t kMaxFree = 2;
  std::mutex mutex_;
  std::vector<std::unique_ptr<TileRasterizer<S>>> free_;
};

struct CpuState : RasterBackendState {
  ~CpuState() override {
    RasterizerPool<float>::Get().Release(std::move(rasterizer_f));
    RasterizerPool<double>::Get().Release(std::move(rasterizer_d));
  }
  std::unique_ptr<TileRasterizer<float>> rasterizer_f;
  std::unique_ptr<TileRasterizer<double>> rasterizer_d;
  torch::ScalarType dtype = torch::kFloat32;
  int64_t count = 0;
  int height = 0, width = 0;
  bool has_semantics = false;
};

template <typename S>
const S* DataOrNull(const torch::Tensor& t) {
  return t.defined() ? t.data_ptr<S>() : nullptr;
}

class CpuRasterBackend : public RasterBackend {
 public:
  std::string Name() const override { return "cpu"; }

  RasterForwardResult Forward(const SurfelTensors& s, const Camera& camera,
                              const RasterSettings& settings) override {
    settings.Validate();
    ATLASGS_CHECK(camera.intrinsics.IsValid(), "RenderSurfels: invalid camera intrinsics");
    const auto dtype = s.means.scalar_type();
    ATLASGS_CHECK(dtype == torch::kFloat32 || dtype == torch::kFloat64,
                  "RenderSurfels: surfel tensors must be float32 or float64");
    const int64_t n = s.means.size(0);
    auto check = [&](const torch::Tensor& t, const char* name, int64_t channels) {
      ATLASGS_CHECK(t.defined(), "RenderSurfels: ", name, " is undefined");
      ATLASGS_CHECK(t.device().is_cpu(), "RenderSurfels: ", name, " must be on the CPU");
      ATLASGS_CHECK(t.scalar_type() == dtype, "RenderSurfels: ", name, " has another dtype than means");
      ATLASGS_CHECK(t.numel() == n * channels && t.size(0) == n, "RenderSurfels: ", name,
                    " must have shape [N, ", channels, "] with N = ", n);
    };
    check(s.means, "means", 3);
    check(s.scales, "scales", 2);
    check(s.quats, "quats", 4);
    check(s.opacities, "opacities", 1);
    check(s.colors, "colors", 3);
    if (s.semantics.defined()) check(s.semantics, "semantics", 4);
    auto state = c10::make_intrusive<CpuState>();
    state->dtype = dtype;
    state->count = n;
    state->height = camera.intrinsics.height;
    state->width = camera.intrinsics.width;
    state->has_semantics = s.semantics.defined();
    const int64_t h = camera.intrinsics.height, w = camera.intrinsics.width;
    const auto opts = torch::TensorOptions().dtype(dtype);
    RasterForwardResult r;
    r.color = torch::empty({h, w, 3}, opts);
    r.depth_sum = torch::empty({h, w}, opts);
    r.alpha = torch::empty({h, w}, opts);
    r.normal = torch::empty({h, w, 3}, opts);
    r.median_depth = torch::empty({h, w}, opts);
    r.distortion = torch::empty({h, w}, opts);
    r.semantics = torch::empty({h, w, 4}, opts);
    r.radii = torch::empty({n}, torch::TensorOptions().dtype(torch::kInt32));
    const KernelOptions kopt = ToKernelOptions(settings);
    auto run = [&](auto zero, auto& rasterizer) {
      using S = decltype(zero);
      const torch::Tensor means = s.means.contiguous(), scales = s.scales.contiguous(),
                          quats = s.quats.contiguous(), opacities = s.opacities.contiguous(),
                          colors = s.colors.contiguous(),
                          semantics = s.semantics.defined() ? s.semantics.contiguous() : torch::Tensor();
      const raster_kernels::SurfelInputs<S> in{n,
                                               means.data_ptr<S>(),
                                               scales.data_ptr<S>(),
                                               quats.data_ptr<S>(),
                                               opacities.data_ptr<S>(),
                                               colors.data_ptr<S>(),
                                               DataOrNull<S>(semantics)};
      const raster_kernels::ImageOutputs<S> out{r.color.data_ptr<S>(),        r.depth_sum.data_ptr<S>(),
                                                r.alpha.data_ptr<S>(),        r.normal.data_ptr<S>(),
                                                r.median_depth.data_ptr<S>(), r.distortion.data_ptr<S>(),
                                                r.semantics.data_ptr<S>()};
      rasterizer = RasterizerPool<S>::Get().Acquire();
      rasterizer->Forward(in, ToCameraParams<S>(camera, settings.background.data()), kopt, out,
                          r.radii.data_ptr<int32_t>());
      r.pixel_pairs = rasterizer->forward_stats().pixel_evals;
    };
    if (dtype == torch::kFloat32)
      run(float(0), state->rasterizer_f);
    else
      run(double(0), state->rasterizer_d);
    r.state = state;
    return r;
  }

  RasterGradients Backward(const RasterBackendState& base, const torch::Tensor& d_color,
                           const torch::Tensor& d_depth_sum, const torch::Tensor& d_alpha,
                           const torch::Tensor& d_normal, const torch::Tensor& d_median,
                           const torch::Tensor& d_distortion, const torch::Tensor& d_semantics) override {
    const auto& state = dynamic_cast<const CpuState&>(base);
    const int64_t n = state.count;
    const auto opts = torch::TensorOptions().dtype(state.dtype);
    RasterGradients g;
    g.means = torch::empty({n, 3}, opts);
    g.scales = torch::empty({n, 2}, opts);
    g.quats = torch::empty({n, 4}, opts);
    g.opacities = torch::empty({n}, opts);
    g.colors = torch::empty({n, 3}, opts);
    g.semantics = torch::empty({n, 4}, opts);
    g.means2d = torch::empty({n, 2}, opts);
    auto prep = [&](const torch::Tensor& t, int64_t channels) {
      if (!t.defined()) return torch::Tensor();
      ATLASGS_CHECK(t.numel() == int64_t(state.height) * state.width * channels,
                    "RasterBackend::Backward: output gradient of the wrong size");
      return t.to(state.dtype).contiguous();
    };
    const torch::Tensor dc = prep(d_color, 3), dd = prep(d_depth_sum, 1), da = prep(d_alpha, 1),
                        dn = prep(d_normal, 3), dm = prep(d_median, 1), dt = prep(d_distortion, 1),
                        ds = prep(d_semantics, 4);
    auto run = [&](auto zero, auto& rasterizer) {
      using S = decltype(zero);
      const raster_kernels::ImageGrads<S> in{DataOrNull<S>(dc), DataOrNull<S>(dd), DataOrNull<S>(da),
                                             DataOrNull<S>(dn), DataOrNull<S>(dm), DataOrNull<S>(dt),
                                             DataOrNull<S>(ds)};
      const raster_kernels::SurfelGrads<S> out{g.means.data_ptr<S>(),     g.scales.data_ptr<S>(),
                                               g.quats.data_ptr<S>(),     g.opacities.data_ptr<S>(),
                                               g.colors.data_ptr<S>(),    g.semantics.data_ptr<S>(),
                                               g.means2d.data_ptr<S>()};
      rasterizer.Backward(in, out);
      g.pixel_pairs = rasterizer.backward_stats().pixel_evals;
    };
    if (state.dtype == torch::kFloat32)
      run(float(0), *state.rasterizer_f);
    else
      run(double(0), *state.rasterizer_d);
    if (!state.has_semantics) g.semantics = torch::Tensor();
    return g;
  }
};

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

std::mutex profile_mutex;
RasterProfile profile;

void RecordForward(RasterProfile::Clock::time_point start, int64_t pairs) {
  const auto end = RasterProfile::Clock::now();
  std::lock_guard<std::mutex> lock(profile_mutex);
  ++profile.forward_calls;
  profile.forward_seconds += std::chrono::duration<double>(end - start).count();
  profile.forward_pairs += pairs;
}

void RecordBackward(RasterProfile::Clock::time_point start, int64_t pairs) {
  const auto end = RasterProfile::Clock::now();
  std::lock_guard<std::mutex> lock(profile_mutex);
  if (profile.backward_calls++ == 0) profile.first_backward_start = start;
  profile.last_backward_end = end;
  profile.backward_seconds += std::chrono::duration<double>(end - start).count();
  profile.backward_pairs += pairs;
}

class SurfelRasterFunction : public torch::autograd::Function<SurfelRasterFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, torch::Tensor means, torch::Tensor scales,
                               torch::Tensor quats, torch::Tensor opacities, torch::Tensor colors,
                               torch::Tensor semantics, torch::Tensor means2d, Camera camera,
                               RasterSettings settings) {
    const auto start = RasterProfile::Clock::now();
    auto backend = GetRasterBackend(settings.backend);
    RasterForwardResult r =
        backend->Forward({means, scales, quats, opacities, colors, semantics}, camera, settings);
    RecordForward(start, r.pixel_pairs);
    ctx->saved_data["state"] = c10::IValue::make_capsule(r.state);
    ctx->saved_data["backend"] = settings.backend;
    ctx->saved_data["has_semantics"] = semantics.defined();
    ctx->mark_non_differentiable({r.radii});
    return {r.color, r.depth_sum, r.alpha, r.normal, r.median_depth, r.distortion, r.semantics, r.radii};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto start = RasterProfile::Clock::now();
    auto backend = GetRasterBackend(ctx->saved_data["backend"].toStringRef());
    auto capsule = ctx->saved_data["state"].toCapsule();
    const auto& state = static_cast<const RasterBackendState&>(*capsule);
    RasterGradients g = backend->Backward(state, grads[0], grads[1], grads[2], grads[3], grads[4],
                                          grads[5], grads[6]);
    RecordBackward(start, g.pixel_pairs);
    return {g.means, g.scales, g.quats, g.opacities, g.colors, g.semantics, g.means2d,
            torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

RasterProfile TakeRasterProfile() {
  std::lock_guard<std::mutex> lock(profile_mutex);
  return std::exchange(profile, RasterProfile{});
}

std::shared_ptr<RasterBackend> MakeCpuRasterBackend() { return std::make_shared<CpuRasterBackend>(); }

std::shared_ptr<RasterBackend> GetRasterBackend(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<RasterBackend>> backends;
  std::lock_guard<std::mutex> lock(mutex);
  if (backends.empty()) backends["cpu"] = MakeCpuRasterBackend();
  auto it = backends.find(name);
  ATLASGS_CHECK(it != backends.end(), "unknown raster backend '", name, "' (available: cpu)");
  return it->second;
}

RenderOutput RenderSurfels(const SurfelTensors& surfels, const Camera& camera,
                           const RasterSettings& settings) {
  ATLASGS_CHECK(surfels.means.defined() && surfels.means.dim() == 2 && surfels.means.size(1) == 3,
                "RenderSurfels: means must have shape [N, 3]");
  const int64_t n = surfels.means.size(0);
  bool needs_grad = false;
  for (const torch::Tensor* t : {&surfels.means, &surfels.scales, &surfels.quats, &surfels.opacities,
                                 &surfels.colors, &surfels.semantics})
    needs_grad = needs_grad || (t->defined() && t->requires_grad());
  RenderOutput out;
  out.means2d = torch::zeros({n, 2}, surfels.means.options().requires_grad(false));
  if (needs_grad) out.means2d.requires_grad_(true);
  ATLASGS_CHECK(surfels.opacities.defined(), "RenderSurfels: opacities is undefined");
  const torch::Tensor opacities = surfels.opacities.reshape({-1});
  const torch::Tensor semantics =
      surfels.semantics.defined() ? surfels.semantics : torch::zeros({n, 4}, surfels.means.options());
  variable_list r = SurfelRasterFunction::apply(surfels.means, surfels.scales, surfels.quats,
                                                opacities, surfels.colors, semantics, out.means2d,
                                                camera, settings);
  out.color = r[0];
  out.depth_sum = r[1];
  out.alpha = r[2];
  out.normal = r[3];
  out.median_depth = r[4];
  out.distortion = r[5];
  out.semantics = r[6];
  out.radii = r[7];
  return out;
}

}  // namespace atlasgs
