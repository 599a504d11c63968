#include "atlasgs/train/view_render.h"

#include "atlasgs/train/losses.h"

namespace atlasgs {

ViewMaps PostProcess(const RenderOutput& out, const Intrinsics& intrinsics) {
  ViewMaps m;
  m.raw = out;
  m.color = out.color;
  m.alpha = out.alpha.clamp_min(1e-5);
  m.depth = torch::nan_to_num(out.depth_sum / m.alpha, 0.0, 0.0, 0.0);
  m.median_depth = torch::nan_to_num(out.median_depth, 0.0, 0.0, 0.0);
  m.normal = NormalizeRenderedNormal(out.normal);
  m.surface_normal = DepthToNormal(m.depth, intrinsics);
  m.distortion = out.distortion;
  m.semantics = NormalizeRenderedSemantics(out.semantics);
  return m;
}

ViewMaps RenderView(const DecodedSurfels& s, const Camera& camera, const RasterSettings& settings) {
  SurfelTensors st{s.means, s.scales, s.quats, s.opacities, s.colors, s.semantics};
  return PostProcess(RenderSurfels(st, camera, settings), camera.intrinsics);
}

// The gradient of the rendered colour's first channel with respect to the surfels' colours
// (C = sum w c + T bg): one backward pass instead of a per-surfel gather in the rasterizer.
torch::Tensor SurfelBlendWeights(const DecodedSurfels& s, const Camera& camera, const RasterSettings& settings) {
  if (s.size() == 0) return torch::zeros({0}, s.means.defined() ? s.means.options() : torch::TensorOptions());
  torch::AutoGradMode grad(true);
  const torch::Tensor colors = torch::zeros_like(s.colors).requires_grad_(true);
  const SurfelTensors st{s.means.detach(), s.scales.detach(), s.quats.detach(), s.opacities.detach(), colors,
                         s.semantics.defined() ? s.semantics.detach() : s.semantics};
  // The rasterizer's autograd node always takes the colours, so the gradient is always defined.
  RenderSurfels(st, camera, settings).color.select(2, 0).sum().backward();
  return colors.grad().select(1, 0).detach().clone();
}

}  // namespace atlasgs
