// Public entry point of the surfel rasterizer: RenderSurfels() on autograd-tracked tensors.
//
//   SurfelTensors s{means, scales, quats, opacities, colors, semantics};
//   RenderOutput out = RenderSurfels(s, camera, settings);
//   loss(out.color, out.depth_sum, ...).backward();
//   // out.means2d.grad(): the densification statistic (see RenderOutput::means2d).
//
// The computation runs in a RasterBackend (CPU today; a CUDA backend can be registered later).
//
// Semantics: the 2DGS surfel rasterizer as modified by AtlasGS (hbb1/diff-surfel-rasterization
// e0ed020 + TIGHTBBOX, 4 semantic channels, detach_sem), see building-blocks.md A3-A7 and
// atlasgs-reference.md 3.1, with the COLMAP pixel convention (pixel (i, j) is evaluated at
// (i + 0.5, j + 0.5) with the camera's own cx, cy: same geometry as the reference's integer centres
// with cx = (W - 1) / 2). Deliberate differences, all documented where they are implemented:
// - support: a surfel is evaluated on the pixels of its screen rectangle |x - centre| <= extent
//   (extent = max(conic half extent at the opacity-aware cutoff, cutoff * sqrt(2)/2)), not on
//   every pixel of the 16x16 tiles its square touches: the image does not depend on tiling;
// - where the low-pass filter wins, the depth is not always the intersection's
//   (RasterSettings::low_pass_depth);
// - the backward is the exact derivative of the forward: zero gradient through the active 0.99
//   alpha clamp, with the intersection's and the clamped low-pass depth the low-pass branch's depth
//   gradient also flows through (u, v), and the low-pass-centre gradient uses the actual cutoff and
//   its dependence on the opacity;
// - the quaternion is normalised inside, with gradient;
// - the plane-distance channel (AtlasGS' visualisation-only output 11) is not produced.
// The backward's float sums depend on how tiles were split over threads (rounding level).
#pragma once

#include <torch/torch.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/scene/camera.h"

namespace atlasgs {

// Per-surfel parameters, already activated except the quaternion. float32 or float64, all the
// same dtype, on the CPU.
struct SurfelTensors {
  torch::Tensor means;      // [N, 3] world
  torch::Tensor scales;     // [N, 2]
  torch::Tensor quats;      // [N, 4] (w, x, y, z), unnormalised: normalised inside, with gradient
  torch::Tensor opacities;  // [N] or [N, 1]
  torch::Tensor colors;     // [N, 3] precomputed
  torch::Tensor semantics;  // [N, 4] class probabilities; may be undefined (zeros)
};

struct RasterSettings {
  std::array<double, 3> background = {0, 0, 0};
  bool detach_semantics = true;  // semantic losses reach only the semantic inputs
  bool tight_bbox = true;        // AtlasGS' opacity-aware cutoff
  bool low_pass_filter = true;
  // The depth (expected, median, distortion) where the low-pass filter draws a surfel. A surfel seen
  // nearly edge-on is drawn by the low-pass filter, where the ray meets its plane far from the
  // centre: e0ed020 (AtlasGS' copy; kIntersection) takes that depth, up to metres off the surfel,
  // with a gradient w.r.t. the rotation that grows without bound as the incidence goes to 0. On the
  // clean street the road surfels within |n . ray| < 0.02 (1 % of them) gave the depth losses'
  // rotation gradients 5-60x those of all the other road surfels together, outweighed the normal and
  // structure terms 40x in the shared rotation MLP, and stood the road up (docs/results.md).
  // kCentre (hbb1/diff-surfel-rasterization's INTERSECT_DEPTH variant) takes the centre's view z,
  // which blurs a plane tiled with sub-pixel surfels by their depth differences; kClamped keeps the
  // intersection where it lies within the disk the surfel can reach (LowPassDepthRadius), which
  // holds both such planes exact and the edge-on gradient bounded.
  raster_kernels::LowPassDepth low_pass_depth = raster_kernels::LowPassDepth::kClamped;
  double near_plane = 0.2;
  double far_plane = 100.0;      // distortion depth mapping
  double alpha_max = 0.99;
  double alpha_min = 1.0 / 255.0;
  double min_transmittance = 1e-4;
  int num_threads = 0;           // 0: OpenMP default
  std::string backend = "cpu";

  void Validate() const;  // throws atlasgs::Error
};

struct RenderOutput {
  torch::Tensor color;         // [H, W, 3]  sum w c + T bg
  torch::Tensor depth_sum;     // [H, W]     sum w z (expected depth = depth_sum / alpha)
  torch::Tensor alpha;         // [H, W]
  torch::Tensor normal;        // [H, W, 3]  sum w n, view space, unnormalised
  torch::Tensor median_depth;  // [H, W]
  torch::Tensor distortion;    // [H, W]
  torch::Tensor semantics;     // [H, W, 4]  sum w p
  torch::Tensor radii;         // [N] int32, screen radius in px, 0 = not visible
  // [N, 2] zeros that require grad when any input does: after backward its .grad() holds the
  // densification statistic of the reference, (dL/dTu.z Tw.z W/2, dL/dTv.z Tw.z H/2), the gradient
  // of the projected centre in NDC units (pixel gradient x W/2, x H/2) from the pixels where the
  // 3D Gaussian (not the low-pass filter) was active. AtlasGS accumulates its norm per view and
  // grows anchors where the mean exceeds 2e-4.
  torch::Tensor means2d;
};

// Backend state kept between forward and backward (opaque to the caller).
struct RasterBackendState : torch::CustomClassHolder {
  ~RasterBackendState() override = default;
};

struct RasterForwardResult {
  torch::Tensor color, depth_sum, alpha, normal, median_depth, distortion, semantics, radii;
  c10::intrusive_ptr<RasterBackendState> state;
  int64_t pixel_pairs = 0;  // (surfel, pixel) pairs evaluated
};

struct RasterGradients {
  torch::Tensor means, scales, quats, opacities, colors, semantics, means2d;
  int64_t pixel_pairs = 0;
};

// A rasterizer implementation on plain (non-autograd) tensors.
class RasterBackend {
 public:
  virtual ~RasterBackend() = default;
  virtual std::string Name() const = 0;
  virtual RasterForwardResult Forward(const SurfelTensors& surfels, const Camera& camera,
                                      const RasterSettings& settings) = 0;
  // Gradients of the output channels (undefined = zero) -> gradients of the inputs.
  virtual RasterGradients Backward(const RasterBackendState& state, const torch::Tensor& d_color,
                                   const torch::Tensor& d_depth_sum, const torch::Tensor& d_alpha,
                                   const torch::Tensor& d_normal, const torch::Tensor& d_median,
                                   const torch::Tensor& d_distortion,
                                   const torch::Tensor& d_semantics) = 0;
};

// The backend named settings.backend ("cpu"); throws if unknown.
std::shared_ptr<RasterBackend> GetRasterBackend(const std::string& name);
std::shared_ptr<RasterBackend> MakeCpuRasterBackend();

RenderOutput RenderSurfels(const SurfelTensors& surfels, const Camera& camera,
                           const RasterSettings& settings = {});

// What RenderSurfels' forward and backward passes cost since the last TakeRasterProfile(), process
// wide. The trainer splits an iteration's backward with it: autograd runs the losses' nodes, then
// the rasterizer's backward, then the decoder's nodes, so the time before the first rasterizer
// backward starts is the losses' and the time after the last one ends is the decoder's.
struct RasterProfile {
  using Clock = std::chrono::steady_clock;
  int forward_calls = 0, backward_calls = 0;
  double forward_seconds = 0, backward_seconds = 0;
  int64_t forward_pairs = 0, backward_pairs = 0;     // (surfel, pixel) pairs evaluated
  Clock::time_point first_backward_start, last_backward_end;  // meaningful when backward_calls > 0
};
// Returns the profile gathered so far and starts a new one.
RasterProfile TakeRasterProfile();

}  // namespace atlasgs
