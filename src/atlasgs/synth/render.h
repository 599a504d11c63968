// Rendering one view of a synthetic scene by exact ray casting.
// GT depth / normal / label / face are those of the pixel-centre ray (pixel (i, j) centre at
// (i + 0.5, j + 0.5)), so they agree with the mesh to floating-point error; the RGB image is the mean of
// aa_grid^2 stratified, jittered rays per pixel (anti-aliasing), shaded by SynthShade (texture.h) or,
// with soft lighting, by the albedo times SynthIrradianceSoft (lighting.h), and encoded with gamma 2.2;
// `linear` keeps that mean before the encoding, for the camera model of synth/image_noise.h.
#pragma once

#include <cstdint>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/raycaster.h"
#include "atlasgs/util/image_io.h"

namespace atlasgs {

struct ViewRender {
  int width = 0, height = 0;
  ImageU8 rgb;                 // RGB8, gamma 2.2
  std::vector<float> linear;   // (H, W, 3) linear radiance, the mean of the anti-aliasing rays
  // Soft lighting only (else empty): the same rays shaded with simple lighting, i.e. the image without
  // Monte Carlo noise, on which the simulated SfM detects its keypoints (see dataset.cc).
  ImageU8 simple_rgb;
  std::vector<float> depth;    // (H, W) z in the camera frame; 0 where the ray hits nothing
  std::vector<float> normal;   // (H, W, 3) camera-frame unit normal facing the camera; 0 where nothing
  std::vector<uint8_t> label;  // (H, W) SemanticLabel; kLabelNone where nothing
  std::vector<int32_t> face;   // (H, W) face index; -1 where nothing
};

struct RenderSettings {
  int aa_grid = 2;
  LightingMode lighting = LightingMode::kSimple;
  SoftLightingModel soft;  // with LightingMode::kSoft
};

ViewRender RenderView(const SynthScene& scene, const RayCaster& caster, const Camera& camera,
                      const RenderSettings& settings, uint64_t seed);
// Simple lighting.
ViewRender RenderView(const SynthScene& scene, const RayCaster& caster, const Camera& camera, int aa_grid,
                      uint64_t seed);

}  // namespace atlasgs
