// Statistics of the camera model of `--image-noise realistic` (synth/image_noise.h).
#include "atlasgs/synth/image_noise.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <vector>

#include "atlasgs/synth/noise.h"

namespace atlasgs {
namespace {

struct Moments {
  double mean = 0, var = 0;
};
Moments MeasureMoments(const std::vector<double>& x) {
  Moments m;
  for (double v : x) m.mean += v;
  m.mean /= x.size();
  for (double v : x) m.var += (v - m.mean) * (v - m.mean);
  m.var /= x.size() - 1;
  return m;
}

TEST(SynthImageNoise, SensorNoiseVarianceIsAffineInTheSignal) {
  const ImageNoiseModel model;
  // Signals well above the read noise, so clipping at 0 does not bias the moments.
  for (double s : {0.03, 0.1, 0.18, 0.4, 0.8, 1.5}) {
    std::vector<double> x(200000);
    for (size_t i = 0; i < x.size(); ++i) x[i] = AddSensorNoise(model, s, synth_noise::Hash(5, i));
    const Moments m = MeasureMoments(x);
    const double expected = model.noise_a * s + model.noise_b;
    EXPECT_NEAR(m.mean, s, 3e-3 * s) << "signal " << s;
    // Relative standard error of a variance from 2e5 samples: ~0.3 %; tolerance 2 %.
    EXPECT_NEAR(m.var / expected, 1.0, 0.02) << "signal " << s;
  }
  // "A few %" at mid grey: the standard deviation at s = 0.18 is 5-9 % of the signal.
  const double rel = std::sqrt(model.noise_a * 0.18 + model.noise_b) / 0.18;
  EXPECT_GT(rel, 0.05);
  EXPECT_LT(rel, 0.09);
}

// A flat patch through the whole pipeline (no vignetting, neutral frame): the 8-bit output, mapped
// back through the tone curve, has the model's mean and variance. Quantisation adds (1/255)^2/12 in
// display units, <1 % of the variance at these levels; tolerance 6 %.
TEST(SynthImageNoise, FlatPatchThroughThePipelineFollowsTheNoiseModel) {
  ImageNoiseModel model;
  model.vignetting_corner = 0;
  const ImageNoiseFrame frame;  // exposure 1, gains 1
  const int w = 256, h = 192;
  for (double s : {0.08, 0.2, 0.5}) {
    const ImageU8 img = ApplyImageNoise(model, frame, w, h, std::vector<float>(w * h * 3, static_cast<float>(s)), 11);
    std::vector<double> x;
    for (uint8_t v : img.pixels) x.push_back(FilmicToneCurveInverse(v / 255.0));
    const Moments m = MeasureMoments(x);
    EXPECT_NEAR(m.mean / s, 1.0, 0.01) << "signal " << s;
    EXPECT_NEAR(m.var / (model.noise_a * s + model.noise_b), 1.0, 0.06) << "signal " << s;
  }
}

TEST(SynthImageNoise, WithoutNoiseAFlatPatchIsOneEightBitLevelOfTheToneCurve) {
  ImageNoiseModel model;
  model.noise_a = model.noise_b = 0;
  model.vignetting_corner = 0;
  ImageNoiseFrame frame;
  frame.exposure = 1.3;
  frame.wb_gains[0] = 1.05;
  frame.wb_gains[2] = 0.97;
  const int w = 40, h = 30;
  const double s = 0.27;
  const ImageU8 img = ApplyImageNoise(model, frame, w, h, std::vector<float>(w * h * 3, static_cast<float>(s)), 3);
  ASSERT_EQ(img.channels, 3);
  ASSERT_EQ(img.pixels.size(), static_cast<size_t>(w * h * 3));
  for (int c = 0; c < 3; ++c) {
    const double expected = 255.0 * FilmicToneCurve(frame.wb_gains[c] * frame.exposure * static_cast<float>(s));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) ASSERT_EQ(img.at(x, y, c), std::lround(expected)) << x << "," << y << "," << c;
  }
}

TEST(SynthImageNoise, ToneCurveIsMonotoneFilmicAndInvertible) {
  EXPECT_EQ(FilmicToneCurve(0), 0);
  EXPECT_EQ(FilmicToneCurve(100), 1);
  double prev = 0;
  for (double x = 0.001; x < 7; x *= 1.05) {  // white (F = 1) at x = 7.24
    const double d = FilmicToneCurve(x);
    EXPECT_GT(d, prev);
    prev = d;
    if (d < 0.999) {
      EXPECT_NEAR(FilmicToneCurveInverse(d), x, 1e-9 * (1 + x));
    }
  }
  // Toe and shoulder: darker than gamma 2.2 in the shadows, compressed highlights.
  EXPECT_LT(FilmicToneCurve(0.02), std::pow(0.02, 1 / 2.2));
  EXPECT_LT(FilmicToneCurve(2.0), 1.0);
  EXPECT_GT(FilmicToneCurve(2.0), 0.95);
}

TEST(SynthImageNoise, ExposureAndWhiteBalanceSpreadsMatchTheModel) {
  const ImageNoiseModel model;
  std::vector<double> ev, lr, lb;
  for (int v = 0; v < 5000; ++v) {
    const ImageNoiseFrame f = DrawImageNoiseFrame(model, 2, v);
    ev.push_back(std::log2(f.exposure / model.exposure_base));
    lr.push_back(std::log(f.wb_gains[0]));
    lb.push_back(std::log(f.wb_gains[2]));
    EXPECT_EQ(f.wb_gains[1], 1.0);
  }
  // Standard error of a standard deviation from 5000 samples: 1 %; tolerance 4 %.
  const Moments e = MeasureMoments(ev), r = MeasureMoments(lr), b = MeasureMoments(lb);
  EXPECT_NEAR(std::sqrt(e.var) / model.exposure_sigma_stops, 1.0, 0.04);
  EXPECT_NEAR(std::sqrt(r.var) / model.wb_sigma, 1.0, 0.04);
  EXPECT_NEAR(std::sqrt(b.var) / model.wb_sigma, 1.0, 0.04);
  EXPECT_NEAR(e.mean, 0.0, 0.06 * model.exposure_sigma_stops);
  EXPECT_NEAR(r.mean, 0.0, 0.06 * model.wb_sigma);
  // Frames differ and are reproducible.
  EXPECT_NE(DrawImageNoiseFrame(model, 2, 0).exposure, DrawImageNoiseFrame(model, 2, 1).exposure);
  EXPECT_EQ(DrawImageNoiseFrame(model, 2, 7).exposure, DrawImageNoiseFrame(model, 2, 7).exposure);
}

TEST(SynthImageNoise, VignettingFallsSmoothlyToTheCornerValue) {
  const ImageNoiseModel model;
  EXPECT_DOUBLE_EQ(Vignetting(model, 0), 1.0);
  EXPECT_NEAR(Vignetting(model, 1), 1 - model.vignetting_corner, 1e-12);
  EXPECT_GE(model.vignetting_corner, 0.2);
  EXPECT_LE(model.vignetting_corner, 0.35);
  // Noise-free pipeline on a flat patch: corner / centre pixel (in linear terms) is V at the corner
  // pixel's centre, within the 8-bit step.
  ImageNoiseModel clean = model;
  clean.noise_a = clean.noise_b = 0;
  clean.blur_sigma_px = 0;
  const int w = 320, h = 240;
  const ImageU8 img = ApplyImageNoise(clean, ImageNoiseFrame(), w, h, std::vector<float>(w * h * 3, 0.4f), 1);
  const double centre = FilmicToneCurveInverse(img.at(w / 2, h / 2, 1) / 255.0);
  const double corner = FilmicToneCurveInverse(img.at(0, 0, 1) / 255.0);
  const double rho = std::hypot(w / 2 - 0.5, h / 2 - 0.5) / std::hypot(w / 2, h / 2);
  EXPECT_NEAR(corner / centre, Vignetting(model, rho), 0.01);
  EXPECT_NEAR(corner / centre, 1 - model.vignetting_corner, 0.015);
  for (int x = 1; x < w / 2; ++x) EXPECT_LE(img.at(x - 1, h / 2, 1), img.at(x, h / 2, 1));  // monotone
}

TEST(SynthImageNoise, BlurHasTheModelSigmaAndKeepsFlatImagesFlat) {
  const ImageNoiseModel model;
  EXPECT_GE(model.blur_sigma_px, 0.5);
  EXPECT_LE(model.blur_sigma_px, 0.8);
  const int w = 21, h = 21;
  std::vector<float> img(w * h * 3, 0.f);
  for (int c = 0; c < 3; ++c) img[(10 * w + 10) * 3 + c] = 1.f;
  BlurImage(model.blur_sigma_px, w, h, &img);
  double sum = 0, m2 = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      sum += img[(y * w + x) * 3];
      m2 += img[(y * w + x) * 3] * (x - 10) * (x - 10);
    }
  EXPECT_NEAR(sum, 1.0, 1e-5);
  // The kernel is truncated at 3 sigma and renormalised, so its variance is a little below sigma^2.
  EXPECT_NEAR(std::sqrt(m2 / sum), model.blur_sigma_px, 0.02);
  std::vector<float> flat(w * h * 3, 0.3f);
  BlurImage(model.blur_sigma_px, w, h, &flat);
  for (float v : flat) EXPECT_NEAR(v, 0.3f, 1e-6);
}

TEST(SynthImageNoise, SameSeedSameImageForAnyThreadCount) {
  const ImageNoiseModel model;
  const int w = 64, h = 48;
  std::vector<float> linear(w * h * 3);
  for (size_t i = 0; i < linear.size(); ++i) linear[i] = static_cast<float>(0.05 + 0.9 * synth_noise::Unit(i * 7919));
  const ImageNoiseFrame frame = DrawImageNoiseFrame(model, 0, 3);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const ImageU8 a = ApplyImageNoise(model, frame, w, h, linear, 42);
  omp_set_num_threads(2);
  const ImageU8 b = ApplyImageNoise(model, frame, w, h, linear, 42);
  omp_set_num_threads(threads);
  const ImageU8 c = ApplyImageNoise(model, frame, w, h, linear, 43);
  EXPECT_EQ(a.pixels, b.pixels);
  EXPECT_NE(a.pixels, c.pixels);
}

}  // namespace
}  // namespace atlasgs
