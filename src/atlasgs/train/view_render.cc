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

}  // namespace atlasgs
