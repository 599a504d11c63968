// Colour maps for looking at depth, normals and semantics.
#pragma once

#include <torch/torch.h>

#include "atlasgs/util/image_io.h"

namespace atlasgs {

// [H,W,3] float in [0,1] -> RGB8.
ImageU8 RgbToImage(const torch::Tensor& rgb);
// [H,W] depth -> blue (near) to red (far) colour map between the 2nd and 98th percentile of valid (> 0) values; 0 -> black.
ImageU8 DepthToImage(const torch::Tensor& depth);
// [H,W,3] unit normals -> (1 - n) / 2 as RGB (the normal-prior PNG encoding, camera-facing bluish).
ImageU8 NormalToImage(const torch::Tensor& normal);
// [H,W,4] probabilities -> palette colour of the argmax (wall, floor, ceiling, other), shaded by confidence.
ImageU8 SemanticsToImage(const torch::Tensor& probabilities);

}  // namespace atlasgs
