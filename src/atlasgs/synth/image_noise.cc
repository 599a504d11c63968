#include "atlasgs/synth/image_noise.h"

#include <algorithm>
#include <cmath>

#include "atlasgs/synth/noise.h"

namespace atlasgs {

using synth_noise::Gaussian;
using synth_noise::Hash;

ImageNoiseFrame DrawImageNoiseFrame(const ImageNoiseModel& model, uint64_t seed, int view) {
  const uint64_t h = Hash(seed, 300, static_cast<uint64_t>(view));
  ImageNoiseFrame f;
  f.exposure = model.exposure_base * std::exp2(model.exposure_sigma_stops * Gaussian(Hash(h, 1)));
  // Auto white balance keeps green and errs on red and blue, independently.
  f.wb_gains[0] = std::exp(model.wb_sigma * Gaussian(Hash(h, 2)));
  f.wb_gains[2] = std::exp(model.wb_sigma * Gaussian(Hash(h, 3)));
  return f;
}

double FilmicToneCurve(double x) {
  x = std::max(x, 0.0);
  const double f = std::min(1.0, x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14));
  return std::pow(f, 1.0 / 2.2);
}

double FilmicToneCurveInverse(double display) {
  // F(x) = y  <=>  (2.51 - 2.43 y) x^2 + (0.03 - 0.59 y) x - 0.14 y = 0, the positive root.
  const double y = std::pow(std::clamp(display, 0.0, 1.0), 2.2);
  const double qa = 2.51 - 2.43 * y, qb = 0.03 - 0.59 * y, qc = -0.14 * y;
  return (-qb + std::sqrt(qb * qb - 4 * qa * qc)) / (2 * qa);
}

double Vignetting(const ImageNoiseModel& model, double rho) {
  const double alpha = 1.0 / std::sqrt(1.0 - model.vignetting_corner) - 1.0;
  const double q = 1.0 + alpha * rho * rho;
  return 1.0 / (q * q);
}

double AddSensorNoise(const ImageNoiseModel& model, double signal, uint64_t h) {
  const double var = model.noise_a * std::max(signal, 0.0) + model.noise_b;
  return std::max(0.0, signal + std::sqrt(var) * Gaussian(h));
}

namespace {
// One 1D pass of `kernel` (radius r) along an axis of `count` pixels `step` pixels apart; the border
// pixel repeats (clamped index). `lines` lines start `line_step` pixels apart.
void BlurPass(const std::vector<double>& kernel, const float* src, float* dst, int lines, size_t line_step,
              int count, size_t step) {
  const int radius = static_cast<int>(kernel.size() / 2);
#pragma omp parallel for schedule(static)
  for (int line = 0; line < lines; ++line)
    for (int i = 0; i < count; ++i)
      for (int c = 0; c < 3; ++c) {
        double acc = 0;
        for (int k = -radius; k <= radius; ++k)
          acc += kernel[k + radius] * src[(line * line_step + std::clamp(i + k, 0, count - 1) * step) * 3 + c];
        dst[(line * line_step + i * step) * 3 + c] = static_cast<float>(acc);
      }
}
}  // namespace

void BlurImage(double sigma_px, int width, int height, std::vector<float>* rgb) {
  if (sigma_px <= 0) return;
  const int radius = static_cast<int>(std::ceil(3 * sigma_px));
  std::vector<double> kernel(2 * radius + 1);
  double sum = 0;
  for (int i = -radius; i <= radius; ++i) sum += kernel[i + radius] = std::exp(-0.5 * i * i / (sigma_px * sigma_px));
  for (double& k : kernel) k /= sum;
  std::vector<float> tmp(rgb->size());
  BlurPass(kernel, rgb->data(), tmp.data(), height, width, width, 1);   // rows
  BlurPass(kernel, tmp.data(), rgb->data(), width, 1, height, width);   // columns
}

ImageU8 ApplyImageNoise(const ImageNoiseModel& model, const ImageNoiseFrame& frame, int width, int height,
                        std::vector<float> linear, uint64_t seed) {
  BlurImage(model.blur_sigma_px, width, height, &linear);
  ImageU8 out{width, height, 3, std::vector<uint8_t>(static_cast<size_t>(width) * height * 3)};
  const double cx = 0.5 * width, cy = 0.5 * height, inv_half_diag2 = 1.0 / (cx * cx + cy * cy);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const size_t pix = static_cast<size_t>(y) * width + x;
      const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
      const double gain = frame.exposure * Vignetting(model, std::sqrt((dx * dx + dy * dy) * inv_half_diag2));
      for (int c = 0; c < 3; ++c) {
        const double s = AddSensorNoise(model, gain * linear[3 * pix + c], Hash(seed, pix, static_cast<uint64_t>(c)));
        out.pixels[3 * pix + c] = static_cast<uint8_t>(std::lround(255.0 * FilmicToneCurve(frame.wb_gains[c] * s)));
      }
    }
  return out;
}

}  // namespace atlasgs
