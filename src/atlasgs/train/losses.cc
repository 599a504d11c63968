#include "atlasgs/train/losses.h"

#include <cmath>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace F = torch::nn::functional;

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

torch::Tensor NormalPriorLoss(const torch::Tensor& prior, const torch::Tensor& rendered_unit,
                              const torch::Tensor& surface, double surface_weight) {
  torch::Tensor loss = MeanCosineDistance(prior, rendered_unit);
  if (surface_weight != 0) loss = loss + surface_weight * MeanCosineDistance(prior, surface);
  return loss;
}

torch::Tensor NormalConsistencyLoss(const torch::Tensor& rendered_unit, const torch::Tensor& surface) {
  return (1 - (rendered_unit * surface).sum(-1)).mean();
}

torch::Tensor PerSurfelNormalConsistencyLoss(const torch::Tensor& normal_sum, const torch::Tensor& surface,
                                             const torch::Tensor& alpha) {
  return NormalConsistencyLoss(normal_sum, surface * alpha.detach().unsqueeze(-1));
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
