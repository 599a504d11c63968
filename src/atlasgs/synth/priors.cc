#include "atlasgs/synth/priors.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/noise.h"

namespace atlasgs {
namespace {

constexpr double kPi = 3.14159265358979323846;
using synth_noise::Gaussian;
using synth_noise::Hash;

void SimulateDepth(const ViewRender& gt, const PriorNoiseModel& noise, uint64_t seed, PriorMaps* out) {
  const int w = gt.width, h = gt.height;
  std::mt19937_64 rng(Hash(seed, 1));
  std::uniform_real_distribution<double> u01(0, 1);
  out->depth_scale = 1 + noise.depth_scale_range * (2 * u01(rng) - 1);
  out->depth_shift = noise.depth_shift_range * (2 * u01(rng) - 1);
  // Low-frequency distortion: three cosines of 0.3-1.5 cycles per image, weights summing to 1.
  double fx[3], fy[3], ph[3], wt[3], wsum = 0;
  for (int j = 0; j < 3; ++j) {
    fx[j] = (0.3 + 1.2 * u01(rng)) * (u01(rng) < 0.5 ? -1 : 1);
    fy[j] = 0.3 + 1.2 * u01(rng);
    ph[j] = 2 * kPi * u01(rng);
    wt[j] = 0.2 + u01(rng);
    wsum += wt[j];
  }
  out->depth.assign(static_cast<size_t>(w) * h, 0.f);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t p = static_cast<size_t>(y) * w + x;
      const double d = gt.depth[p];
      if (d <= 0) continue;
      double dist = 0;
      for (int j = 0; j < 3; ++j)
        dist += wt[j] / wsum * std::cos(2 * kPi * (fx[j] * (x + 0.5) / w + fy[j] * (y + 0.5) / h) + ph[j]);
      const double e = noise.depth_noise * Gaussian(Hash(seed, 2, p));
      const double v = (out->depth_scale * d + out->depth_shift) * (1 + noise.depth_distortion * dist) * (1 + e);
      out->depth[p] = static_cast<float>(std::max(v, 1e-3));
    }
}

void SimulateNormals(const ViewRender& gt, const Intrinsics& k, const PriorNoiseModel& noise, uint64_t seed,
                     PriorMaps* out) {
  const int w = gt.width, h = gt.height;
  const size_t n = static_cast<size_t>(w) * h;
  std::vector<float> blurred = gt.normal;
  if (noise.normal_blur_sigma_px > 0) {
    // Separable Gaussian over valid pixels only (normalised by the summed weights of valid pixels).
    const double sigma = noise.normal_blur_sigma_px;
    const int radius = static_cast<int>(std::ceil(3 * sigma));
    std::vector<double> kernel(2 * radius + 1);
    for (int i = -radius; i <= radius; ++i) kernel[i + radius] = std::exp(-0.5 * i * i / (sigma * sigma));
    std::vector<float> valid(n), tmp(n * 3), tmp_w(n);
    for (size_t p = 0; p < n; ++p) valid[p] = gt.depth[p] > 0 ? 1.f : 0.f;
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double acc[3] = {0, 0, 0}, wsum = 0;
        for (int i = -radius; i <= radius; ++i) {
          const int xx = std::clamp(x + i, 0, w - 1);
          const size_t q = static_cast<size_t>(y) * w + xx;
          const double kw = kernel[i + radius] * valid[q];
          for (int c = 0; c < 3; ++c) acc[c] += kw * gt.normal[3 * q + c];
          wsum += kw;
        }
        const size_t p = static_cast<size_t>(y) * w + x;
        for (int c = 0; c < 3; ++c) tmp[3 * p + c] = static_cast<float>(acc[c]);
        tmp_w[p] = static_cast<float>(wsum);
      }
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double acc[3] = {0, 0, 0};
        for (int i = -radius; i <= radius; ++i) {
          const int yy = std::clamp(y + i, 0, h - 1);
          const size_t q = static_cast<size_t>(yy) * w + x;
          for (int c = 0; c < 3; ++c) acc[c] += kernel[i + radius] * tmp[3 * q + c];
        }
        const size_t p = static_cast<size_t>(y) * w + x;
        for (int c = 0; c < 3; ++c) blurred[3 * p + c] = static_cast<float>(acc[c]);
      }
  }
  // Angular noise: a Gaussian tangent offset whose Rayleigh-distributed angle has mean ~normal_noise_deg.
  const double sigma_t = noise.normal_noise_deg * kPi / 180.0 / std::sqrt(kPi / 2);
  out->normal.assign(n * 3, 0.f);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t p = static_cast<size_t>(y) * w + x;
      Eigen::Vector3d nv(blurred[3 * p], blurred[3 * p + 1], blurred[3 * p + 2]);
      if (gt.depth[p] <= 0 || nv.norm() < 1e-6) {
        nv = Eigen::Vector3d(0, 0, -1);  // sky: facing the camera (depth prior is 0 there)
      } else {
        nv.normalize();
        if (sigma_t > 0) {
          const Eigen::Vector3d helper = std::abs(nv.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
          const Eigen::Vector3d t1 = nv.cross(helper).normalized(), t2 = nv.cross(t1);
          nv = (nv + sigma_t * (Gaussian(Hash(seed, 3, p)) * t1 + Gaussian(Hash(seed, 4, p)) * t2)).normalized();
        }
        const Eigen::Vector3d ray((x + 0.5 - k.cx) / k.fx, (y + 0.5 - k.cy) / k.fy, 1.0);
        if (nv.dot(ray) > 0) nv = -nv;
      }
      for (int c = 0; c < 3; ++c) out->normal[3 * p + c] = static_cast<float>(nv[c]);
    }
}

// Two-pass chamfer distance (in pixels, 1 / sqrt 2 weights) to the nearest label boundary.
std::vector<float> BoundaryDistance(const std::vector<uint8_t>& label, int w, int h) {
  std::vector<float> d(label.size(), 1e9f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t p = static_cast<size_t>(y) * w + x;
      const uint8_t l = label[p];
      if ((x > 0 && label[p - 1] != l) || (x + 1 < w && label[p + 1] != l) || (y > 0 && label[p - w] != l) ||
          (y + 1 < h && label[p + w] != l))
        d[p] = 0.f;
    }
  const float a = 1.f, b = 1.41421356f;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float& v = d[static_cast<size_t>(y) * w + x];
      if (x > 0) v = std::min(v, d[static_cast<size_t>(y) * w + x - 1] + a);
      if (y > 0) {
        v = std::min(v, d[static_cast<size_t>(y - 1) * w + x] + a);
        if (x > 0) v = std::min(v, d[static_cast<size_t>(y - 1) * w + x - 1] + b);
        if (x + 1 < w) v = std::min(v, d[static_cast<size_t>(y - 1) * w + x + 1] + b);
      }
    }
  for (int y = h - 1; y >= 0; --y)
    for (int x = w - 1; x >= 0; --x) {
      float& v = d[static_cast<size_t>(y) * w + x];
      if (x + 1 < w) v = std::min(v, d[static_cast<size_t>(y) * w + x + 1] + a);
      if (y + 1 < h) {
        v = std::min(v, d[static_cast<size_t>(y + 1) * w + x] + a);
        if (x + 1 < w) v = std::min(v, d[static_cast<size_t>(y + 1) * w + x + 1] + b);
        if (x > 0) v = std::min(v, d[static_cast<size_t>(y + 1) * w + x - 1] + b);
      }
    }
  return d;
}

void SimulateSemantics(const ViewRender& gt, const PriorNoiseModel& noise, uint64_t seed, PriorMaps* out) {
  const int w = gt.width, h = gt.height;
  const size_t n = static_cast<size_t>(w) * h;
  // 1. Boundary errors: sample GT through a smooth random displacement field.
  std::vector<uint8_t> label = gt.label;
  if (noise.semantic_boundary_px > 0) {
    // Value noise has an RMS of ~0.45: scale it so that the RMS displacement per axis is boundary_px.
    const double amp = noise.semantic_boundary_px / 0.45, cell = 10.0;
    const uint64_t sx = Hash(seed, 5), sy = Hash(seed, 6);
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double dx = amp * synth_noise::ValueNoise2(x / cell, y / cell, sx);
        const double dy = amp * synth_noise::ValueNoise2(x / cell, y / cell, sy);
        const int xx = std::clamp(static_cast<int>(std::lround(x + dx)), 0, w - 1);
        const int yy = std::clamp(static_cast<int>(std::lround(y + dy)), 0, h - 1);
        label[static_cast<size_t>(y) * w + x] = gt.label[static_cast<size_t>(yy) * w + xx];
      }
  }
  // 2. Mislabelled blobs (noisy-edged disks) until ~blob_fraction of the image is covered.
  std::vector<uint8_t> in_blob(n, 0);
  if (noise.semantic_blob_fraction > 0) {
    std::mt19937_64 rng(Hash(seed, 7));
    std::uniform_real_distribution<double> u01(0, 1);
    const size_t target = static_cast<size_t>(noise.semantic_blob_fraction * n);
    size_t covered = 0;
    for (int attempt = 0; covered < target && attempt < 1000; ++attempt) {
      const int cx = static_cast<int>(u01(rng) * w), cy = static_cast<int>(u01(rng) * h);
      const uint8_t under = label[static_cast<size_t>(cy) * w + cx];
      if (under == kLabelNone) continue;
      const uint8_t wrong = static_cast<uint8_t>((under + 1 + static_cast<int>(u01(rng) * 3)) % 4);
      const double r = (0.03 + 0.05 * u01(rng)) * std::min(w, h);
      const uint64_t edge_seed = rng();
      const int ri = static_cast<int>(std::ceil(1.4 * r));
      for (int y = std::max(0, cy - ri); y <= std::min(h - 1, cy + ri); ++y)
        for (int x = std::max(0, cx - ri); x <= std::min(w - 1, cx + ri); ++x) {
          const double ang = std::atan2(y - cy, x - cx);
          const double rr = r * (1 + 0.35 * synth_noise::ValueNoise2(std::cos(ang) * 2 + 5, std::sin(ang) * 2 + 5, edge_seed));
          const size_t p = static_cast<size_t>(y) * w + x;
          if (std::hypot(x - cx, y - cy) > rr || label[p] == kLabelNone || in_blob[p]) continue;
          label[p] = wrong;
          in_blob[p] = 1;
          ++covered;
        }
    }
  }
  // 3. Confidence and probabilities.
  const bool exact = noise.semantic_boundary_px == 0 && noise.semantic_blob_fraction == 0;
  std::vector<float> dist;
  if (!exact) dist = BoundaryDistance(label, w, h);
  out->label = label;
  out->probabilities.assign(n * 4, 0.f);
  out->confidence.assign(n, 1.f);
  for (size_t p = 0; p < n; ++p) {
    if (label[p] == kLabelNone) {  // sees nothing: "other" with the reference's void confidence
      out->probabilities[4 * p + kLabelOther] = 1.f;
      out->confidence[p] = 0.1f;
      continue;
    }
    double conf = 1.0;
    if (!exact) {
      conf = 1.0 - 0.5 * std::exp(-0.5 * dist[p] * dist[p] / 4.0);
      if (in_blob[p]) conf = std::min(conf, 0.4 + 0.1 * synth_noise::Unit(Hash(seed, 8, p)));
    }
    for (int c = 0; c < 4; ++c) out->probabilities[4 * p + c] = static_cast<float>((1 - conf) / 4);
    out->probabilities[4 * p + label[p]] += static_cast<float>(conf);
    out->confidence[p] = static_cast<float>(conf);
  }
}

}  // namespace

PriorMaps SimulatePriors(const ViewRender& gt, const Intrinsics& intrinsics, const PriorNoiseModel& noise,
                         uint64_t seed) {
  PriorMaps out;
  out.width = gt.width;
  out.height = gt.height;
  SimulateDepth(gt, noise, seed, &out);
  SimulateNormals(gt, intrinsics, noise, seed, &out);
  SimulateSemantics(gt, noise, seed, &out);
  return out;
}

ImageU8 EncodeNormalPng(const std::vector<float>& normal, int width, int height) {
  ImageU8 img;
  img.width = width;
  img.height = height;
  img.channels = 3;
  img.pixels.resize(static_cast<size_t>(width) * height * 3);
  for (size_t i = 0; i < img.pixels.size(); ++i)
    img.pixels[i] = static_cast<uint8_t>(std::clamp(std::lround(255.0 * (1.0 - normal[i]) / 2.0), 0l, 255l));
  return img;
}

}  // namespace atlasgs
