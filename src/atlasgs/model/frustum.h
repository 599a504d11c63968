// Conservative view-frustum culling of bounding spheres: the anchor model's visibility test (each
// anchor with the reach of its offsets and surfel scales).
#pragma once

#include <torch/torch.h>

#include "atlasgs/scene/camera.h"

namespace atlasgs {

// Indices (int64, ascending) of the spheres (centres [N,3] world, radii [N]) that may reach the
// camera's image: in front of `near_plane` and within the four side planes of the image, widened
// by `margin_px` pixels (for footprints that extend beyond the sphere, e.g. a low-pass filter).
torch::Tensor SpheresInFrustum(const torch::Tensor& centers, const torch::Tensor& radii, const Camera& camera,
                               double near_plane, double margin_px = 0);

}  // namespace atlasgs
