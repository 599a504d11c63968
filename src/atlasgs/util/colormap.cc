#include "atlasgs/util/colormap.h"

#include <algorithm>
#include <cmath>

namespace atlasgs {
namespace {

ImageU8 FromFloat(const torch::Tensor& hwc) {
  const torch::Tensor u8 = (hwc.detach().to(torch::kFloat32).clamp(0, 1) * 255.0f).round().to(torch::kUInt8).contiguous();
  ImageU8 img;
  img.height = static_cast<int>(u8.size(0));
  img.width = static_cast<int>(u8.size(1));
  img.channels = static_cast<int>(u8.size(2));
  img.pixels.assign(u8.data_ptr<uint8_t>(), u8.data_ptr<uint8_t>() + u8.numel());
  return img;
}

// Rainbow-like map through dark blue, cyan, green, yellow, red (piecewise linear): near = blue.
void DepthColor(double t, float* rgb) {
  static const float kStops[5][3] = {{0.10f, 0.10f, 0.55f}, {0.10f, 0.75f, 0.90f}, {0.20f, 0.80f, 0.25f},
                                     {0.95f, 0.85f, 0.15f}, {0.80f, 0.10f, 0.10f}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(t));
  const float f = static_cast<float>(t - i);
  for (int c = 0; c < 3; ++c) rgb[c] = kStops[i][c] * (1 - f) + kStops[i + 1][c] * f;
}

}  // namespace

ImageU8 RgbToImage(const torch::Tensor& rgb) { return FromFloat(rgb); }

ImageU8 DepthToImage(const torch::Tensor& depth_in) {
  const torch::Tensor depth = depth_in.detach().to(torch::kFloat32).contiguous();
  const torch::Tensor valid = depth.masked_select(depth > 0);
  float lo = 0, hi = 1;
  if (valid.numel() > 0) {
    const torch::Tensor sorted = std::get<0>(valid.sort());
    lo = sorted[static_cast<int64_t>(0.02 * (sorted.numel() - 1))].item<float>();
    hi = sorted[static_cast<int64_t>(0.98 * (sorted.numel() - 1))].item<float>();
    if (hi <= lo) hi = lo + 1e-3f;
  }
  torch::Tensor out = torch::zeros({depth.size(0), depth.size(1), 3});
  auto d = depth.accessor<float, 2>();
  auto o = out.accessor<float, 3>();
  for (int64_t y = 0; y < depth.size(0); ++y)
    for (int64_t x = 0; x < depth.size(1); ++x)
      if (d[y][x] > 0) DepthColor((d[y][x] - lo) / (hi - lo), &o[y][x][0]);
  return FromFloat(out);
}

ImageU8 NormalToImage(const torch::Tensor& normal) {
  const torch::Tensor n = normal.detach().to(torch::kFloat32);
  const torch::Tensor valid = (n.norm(2, -1, true) > 1e-3).to(torch::kFloat32);
  return FromFloat((1 - n) / 2 * valid);
}

ImageU8 SemanticsToImage(const torch::Tensor& probabilities) {
  static const float kPalette[4][3] = {{0.85f, 0.55f, 0.25f},   // wall: orange
                                       {0.30f, 0.70f, 0.30f},   // floor: green
                                       {0.35f, 0.55f, 0.95f},   // ceiling: blue
                                       {0.75f, 0.75f, 0.75f}};  // other: grey
  const torch::Tensor p = probabilities.detach().to(torch::kFloat32);
  const auto [conf, label] = p.max(-1);
  const torch::Tensor palette = torch::from_blob(const_cast<float*>(&kPalette[0][0]), {4, 3}).clone();
  const torch::Tensor total = p.sum(-1, true).clamp(0, 1);  // dims empty pixels
  return FromFloat(palette.index({label}) * (0.4 + 0.6 * conf.unsqueeze(-1)) * total);
}

}  // namespace atlasgs
