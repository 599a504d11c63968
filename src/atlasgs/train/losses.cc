#include "atlasgs/train/losses.h"

#include <cmath>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace F = torch::nn::functional;

torch::Tensor RgbLoss(const torch::Tensor& image, const torch::Tensor& target, double lambda_dssim) {
  return (1 - lambda_dssim) * MeanAbsoluteError(image, target) + lambda_dssim * (1 - Ssim(image, target));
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
