// Rendering one view of a trained model into the maps the losses, the `render` command and mesh
// extraction use (post-processing as the reference's render.py).
#pragma once

#include <torch/torch.h>

#include "atlasgs/model/anchor_model.h"
#include "atlasgs/raster/render.h"

namespace atlasgs {

struct ViewMaps {
  torch::Tensor color;           // [H,W,3]
  torch::Tensor alpha;           // [H,W] clamped >= 1e-5
  torch::Tensor depth;           // [H,W] expected depth = sum w z / alpha (the reference's surf_depth)
  torch::Tensor median_depth;    // [H,W]
  torch::Tensor normal;          // [H,W,3] rendered normal, camera frame, unit (|n| + 1e-5)
  torch::Tensor surface_normal;  // [H,W,3] from the depth map, camera frame
  torch::Tensor distortion;      // [H,W]
  torch::Tensor semantics;       // [H,W,4] L1-normalised
  RenderOutput raw;              // rasterizer outputs (radii, means2d for the growth statistic)
};

ViewMaps PostProcess(const RenderOutput& out, const Intrinsics& intrinsics);
ViewMaps RenderView(const DecodedSurfels& surfels, const Camera& camera, const RasterSettings& settings);
// Each surfel's blend weights summed over the view's pixels, sum_pixels w_i [M] (they add up to the
// rendered alpha summed over the image): how much of the view a surfel makes. Renders with autograd
// on whatever the caller's grad mode; the inputs are not differentiated.
torch::Tensor SurfelBlendWeights(const DecodedSurfels& surfels, const Camera& camera, const RasterSettings& settings);

}  // namespace atlasgs
