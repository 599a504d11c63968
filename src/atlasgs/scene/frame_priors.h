// Loading of per-frame images and priors into tensors, shared by the layout readers.
// Shapes are checked against the image; every error names the file.
#pragma once

#include <torch/torch.h>

#include <filesystem>

#include "atlasgs/util/npy.h"

namespace atlasgs {

// [H,W,3] float RGB in [0,1].
torch::Tensor LoadRgb(const std::filesystem::path& path);
// An npy array as a float tensor of its own shape.
torch::Tensor NpyToTensor(const NpyArray& array);
// [H,W] depth from (H,W) or (H,W,1) or (1,H,W) npy; non-finite and values outside (0, max_depth) -> 0.
// `far` (optional): [H,W] 1 where the file has a finite depth >= max_depth (a surface beyond the cap,
// unlike 0, NaN or +inf: no surface or the sky).
torch::Tensor LoadDepthNpy(const std::filesystem::path& path, int width, int height, double max_depth,
                           torch::Tensor* far = nullptr);

// How stored normals map to camera-frame normals facing the camera.
enum class NormalEncoding {
  kNegatedUnit,  // AtlasGS/StableNormal: n = -(2x - 1), x in [0,1]
  kUnit,         // MonoSDF/Omnidata: n = 2x - 1
};
// [H,W,3] unit normals from a PNG (RGB8) or an npy of shape (3,H,W) or (H,W,3) with values in [0,1].
torch::Tensor LoadNormals(const std::filesystem::path& path, int width, int height, NormalEncoding encoding);

// Semantics from an npz with 'probabilities' (H,W,4) or (H,W,5) and 'confidence' (H,W), or a label PNG
// with values 0..4 (confidence 1; 255 = void -> "other" with confidence 0.1, the reference's void rule).
// A 5th class is "sky": where it is the most probable class (label 4), *sky is 1, the 4 structure
// classes get confidence 0 there (no semantic loss on the sky); *sky stays undefined when the file
// has no sky class.
void LoadSemantics(const std::filesystem::path& path, int width, int height, torch::Tensor* prob,
                   torch::Tensor* conf, torch::Tensor* sky);
// [H,W] mask in {0,1} from a PNG (nonzero = keep) or npy (nonzero = keep).
torch::Tensor LoadMask(const std::filesystem::path& path, int width, int height);

// Downscaling with area averaging. Depth averages valid pixels only; normals are renormalised;
// probabilities renormalised; masks keep a pixel if most of its area is kept.
torch::Tensor ResizeImage(const torch::Tensor& hwc, int width, int height);
torch::Tensor ResizeDepth(const torch::Tensor& hw, int width, int height);
torch::Tensor ResizeNormals(const torch::Tensor& hw3, int width, int height);
torch::Tensor ResizeProbabilities(const torch::Tensor& hwc, int width, int height);
torch::Tensor ResizeMask(const torch::Tensor& hw, int width, int height);

}  // namespace atlasgs
