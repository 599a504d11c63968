#include "atlasgs/train/losses.h"

#include <cmath>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace F = torch::nn::functional;

namespace {

// 1D Gaussian taps; the 11x11 window is their outer product, so SSIM filters separably (two
// 11-tap passes instead of one 121-tap pass, same result with zero padding).
torch::Tensor GaussianTaps(int size, double sigma, torch::ScalarType dtype) {
  torch::Tensor x = torch::arange(size, torch::TensorOptions().dtype(torch::kFloat64)) - (size / 2);
  torch::Tensor g = torch::exp(-(x * x) / (2 * sigma * sigma));
  return (g / g.sum()).to(dtype);
}

// [H,W,C] -> [1,C,H,W]
torch::Tensor ToNchw(const torch::Tensor& hwc) { return hwc.permute({2, 0, 1}).unsqueeze(0); }

}  // namespace

torch::Tensor Ssim(const torch::Tensor& image, const torch::Tensor& target) {
  const int64_t c = image.size(2);
  const torch::Tensor g = GaussianTaps(11, 1.5, image.scalar_type());
  const torch::Tensor wx = g.view({1, 1, 1, 11}).expand({c, 1, 1, 11}).contiguous();
  const torch::Tensor wy = g.view({1, 1, 11, 1}).expand({c, 1, 11, 1}).contiguous();
  auto filt = [&](const torch::Tensor& x) {
    const torch::Tensor h = F::conv2d(x, wx, F::Conv2dFuncOptions().padding({0, 5}).groups(c));
    return F::conv2d(h, wy, F::Conv2dFuncOptions().padding({5, 0}).groups(c));
  };
  const torch::Tensor x = ToNchw(image), y = ToNchw(target);
  const torch::Tensor mu_x = filt(x), mu_y = filt(y);
  const torch::Tensor sxx = filt(x * x) - mu_x * mu_x;
  const torch::Tensor syy = filt(y * y) - mu_y * mu_y;
  const torch::Tensor sxy = filt(x * y) - mu_x * mu_y;
  const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  const torch::Tensor map = ((2 * mu_x * mu_y + c1) * (2 * sxy + c2)) /
                            ((mu_x * mu_x + mu_y * mu_y + c1) * (sxx + syy + c2));
  return map.mean();
}

torch::Tensor RgbLoss(const torch::Tensor& image, const torch::Tensor& target, double lambda_dssim) {
  return (1 - lambda_dssim) * (image - target).abs().mean() + lambda_dssim * (1 - Ssim(image, target));
}

torch::Tensor ScaleShiftInvariantDepthLoss(const torch::Tensor& depth, const torch::Tensor& target,
                                           const torch::Tensor& mask_in, double alpha, int scales) {
  const torch::Tensor m = mask_in.to(depth.scalar_type());
  // 2x2 normal equations: [a00 a01; a01 a11] [s; t] = [b0; b1].
  const torch::Tensor a00 = (m * depth * depth).sum(), a01 = (m * depth).sum(), a11 = m.sum();
  const torch::Tensor b0 = (m * depth * target).sum(), b1 = (m * target).sum();
  const torch::Tensor det = a00 * a11 - a01 * a01;
  if (a11.item<double>() < 2 || std::abs(det.item<double>()) < 1e-12) return (depth * 0).sum();
  const torch::Tensor s = (a11 * b0 - a01 * b1) / det;
  const torch::Tensor t = (-a01 * b0 + a00 * b1) / det;
  const torch::Tensor r = m * (s * depth + t - target);
  const torch::Tensor data = (r * r).sum() / (2 * a11);
  torch::Tensor grad = torch::zeros({}, depth.options());
  for (int k = 0; k < scales; ++k) {
    const int64_t step = int64_t{1} << k;
    const torch::Tensor rs = r.slice(0, 0, r.size(0), step).slice(1, 0, r.size(1), step);
    const torch::Tensor ms = m.slice(0, 0, m.size(0), step).slice(1, 0, m.size(1), step);
    const torch::Tensor n = ms.sum();
    if (n.item<double>() == 0) continue;
    const torch::Tensor gx = (rs.slice(1, 1) - rs.slice(1, 0, -1)).abs() * (ms.slice(1, 1) * ms.slice(1, 0, -1));
    const torch::Tensor gy = (rs.slice(0, 1) - rs.slice(0, 0, -1)).abs() * (ms.slice(0, 1) * ms.slice(0, 0, -1));
    grad = grad + (gx.sum() + gy.sum()) / n;
  }
  return data + alpha * grad;
}

torch::Tensor DepthToCameraPoints(const torch::Tensor& depth, const Intrinsics& k) {
  const int64_t h = depth.size(0), w = depth.size(1);
  auto opts = depth.options();
  const torch::Tensor xs = (torch::arange(w, opts) + 0.5 - k.cx) / k.fx;
  const torch::Tensor ys = (torch::arange(h, opts) + 0.5 - k.cy) / k.fy;
  return torch::stack({depth * xs.unsqueeze(0), depth * ys.unsqueeze(1), depth}, -1);
}

torch::Tensor DepthToNormal(const torch::Tensor& depth, const Intrinsics& k) {
  const torch::Tensor pts = DepthToCameraPoints(depth, k);  // [H,W,3]
  const torch::Tensor dy = pts.slice(0, 2).slice(1, 1, -1) - pts.slice(0, 0, -2).slice(1, 1, -1);
  const torch::Tensor dx = pts.slice(0, 1, -1).slice(1, 2) - pts.slice(0, 1, -1).slice(1, 0, -2);
  const torch::Tensor n = F::normalize(torch::cross(dy, dx, -1), F::NormalizeFuncOptions().dim(-1));
  return F::pad(n.permute({2, 0, 1}), F::PadFuncOptions({1, 1, 1, 1})).permute({1, 2, 0});
}

torch::Tensor NormalizeRenderedNormal(const torch::Tensor& normal_sum) {
  return normal_sum / (normal_sum.norm(2, -1, true) + 1e-5);
}

torch::Tensor CosineSimilarity(const torch::Tensor& a, const torch::Tensor& b) {
  return (a * b).sum(-1) / (a.norm(2, -1) * b.norm(2, -1)).clamp_min(1e-8);
}

torch::Tensor NormalPriorLoss(const torch::Tensor& prior, const torch::Tensor& rendered_unit,
                              const torch::Tensor& surface, double surface_weight) {
  torch::Tensor loss = (1 - CosineSimilarity(prior, rendered_unit)).mean();
  if (surface_weight != 0) loss = loss + surface_weight * (1 - CosineSimilarity(prior, surface)).mean();
  return loss;
}

torch::Tensor NormalConsistencyLoss(const torch::Tensor& rendered_unit, const torch::Tensor& surface) {
  return (1 - (rendered_unit * surface).sum(-1)).mean();
}

torch::Tensor NormalizeRenderedSemantics(const torch::Tensor& semantic_sum) {
  return semantic_sum / semantic_sum.abs().sum(-1, true).clamp_min(1e-8);
}

torch::Tensor SemanticLoss(const torch::Tensor& semantics, const torch::Tensor& target_prob,
                           const torch::Tensor& confidence) {
  const torch::Tensor logits = torch::log(semantics.clamp(1e-6, 1 - 1e-6));
  const torch::Tensor ce = -(target_prob * torch::log_softmax(logits, -1)).sum(-1);
  return (ce * confidence).mean();
}

double Psnr(const torch::Tensor& image, const torch::Tensor& target) {
  torch::NoGradGuard g;
  const double mse = (image.clamp(0, 1) - target.clamp(0, 1)).pow(2).mean().item<double>();
  return 10.0 * std::log10(1.0 / std::max(mse, 1e-20));
}

double PsnrPerChannelMean(const torch::Tensor& image, const torch::Tensor& target) {
  torch::NoGradGuard g;
  const torch::Tensor mse = (image.clamp(0, 1) - target.clamp(0, 1)).pow(2).reshape({-1, image.size(-1)}).mean(0);
  return (10.0 * torch::log10(1.0 / mse.clamp_min(1e-20))).mean().item<double>();
}

}  // namespace atlasgs
