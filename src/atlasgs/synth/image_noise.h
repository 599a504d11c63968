// Camera model of `--image-noise realistic`: turns the renderer's anti-aliased linear radiance of a
// view into the 8-bit image a phone camera would record. Stages, in the order light meets them
// (parameters in ImageNoiseModel, synth/options.h; docs/synth.md has the derivation of the values):
//
//   1. optics, blur        E1 = G_sigma * L           separable Gaussian, clamped at the border
//   2. optics, vignetting  E2 = V(rho) E1,  V = 1 / (1 + alpha rho^2)^2   (cos^4 law of an effective
//                          field angle tan^2 = alpha rho^2; rho = distance to the image centre / half
//                          diagonal, alpha set so that V(1) = 1 - vignetting_corner)
//   3. exposure            s = e_v E2,  e_v = exposure_base * 2^(exposure_sigma_stops * z_v)
//   4. sensor noise        s' = max(0, s + sqrt(a s + b) n),  n ~ N(0, 1) per pixel and channel
//                          (the Gaussian form of the Poisson-Gaussian model: var = a * mean + b)
//   5. white balance       c = g_c s'_c,  g = (exp(wb_sigma z_r), 1, exp(wb_sigma z_b))
//   6. tone curve          D = T(c) = F(c)^(1/2.2), F(x) = min(1, x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14))
//                          (Narkowicz's fit of the ACES filmic curve, then display gamma)
//   7. quantisation        round(255 D)
//
// z_v, z_r, z_b ~ N(0, 1) are drawn per frame from (seed, view); n from (seed, view, pixel, channel),
// so the image is the same for any thread count.
#pragma once

#include <cstdint>
#include <vector>

#include "atlasgs/synth/options.h"
#include "atlasgs/util/image_io.h"

namespace atlasgs {

// What the camera did in one frame (recorded in gt/scene.json).
struct ImageNoiseFrame {
  double exposure = 1;                // e_v
  double wb_gains[3] = {1, 1, 1};     // g_r, g_g (= 1), g_b
};

// Per-frame exposure and white balance of view `view`.
ImageNoiseFrame DrawImageNoiseFrame(const ImageNoiseModel& model, uint64_t seed, int view);

// T: linear signal -> display value in [0, 1], and its inverse on [0, 1).
double FilmicToneCurve(double x);
double FilmicToneCurveInverse(double display);
// V(rho) for rho = distance to the image centre / half diagonal.
double Vignetting(const ImageNoiseModel& model, double rho);
// Stage 4 for one sample: `h` is its hash.
double AddSensorNoise(const ImageNoiseModel& model, double signal, uint64_t h);
// Stage 1 on a (H, W, 3) float image, in place.
void BlurImage(double sigma_px, int width, int height, std::vector<float>* rgb);

// All stages on the (H, W, 3) linear radiance `linear`; `seed` keys the per-pixel noise of this view.
ImageU8 ApplyImageNoise(const ImageNoiseModel& model, const ImageNoiseFrame& frame, int width, int height,
                        std::vector<float> linear, uint64_t seed);

}  // namespace atlasgs
