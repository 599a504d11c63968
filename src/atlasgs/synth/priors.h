// Simulated monocular priors (depth, normals, semantics) from the ground truth of a view; the noise
// model and its amplitudes are documented in synth/options.h (PriorNoiseModel).
#pragma once

#include <cstdint>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/synth/options.h"
#include "atlasgs/synth/render.h"
#include "atlasgs/util/image_io.h"

namespace atlasgs {

struct PriorMaps {
  int width = 0, height = 0;
  std::vector<float> depth;          // (H, W) metric z-depth prior, 0 = invalid (sky)
  std::vector<float> normal;         // (H, W, 3) camera-frame unit normal facing the camera
  std::vector<float> probabilities;  // (H, W, 4) [wall, floor, ceiling, other], sums to 1
  std::vector<float> confidence;     // (H, W) in (0, 1]
  std::vector<uint8_t> label;        // (H, W) argmax label of the prior (kLabelNone: sky)
  // Per-image depth affine actually drawn (prior ~ scale * gt + shift before distortion/noise).
  double depth_scale = 1, depth_shift = 0;
};

PriorMaps SimulatePriors(const ViewRender& gt, const Intrinsics& intrinsics, const PriorNoiseModel& noise,
                         uint64_t seed);

// The reference decodes n = -(2 rgb / 255 - 1): encode rgb = round(255 (1 - n) / 2).
ImageU8 EncodeNormalPng(const std::vector<float>& normal, int width, int height);

}  // namespace atlasgs
