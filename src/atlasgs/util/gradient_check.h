// Finite-difference gradient check for unit tests (header-only, test binaries only).
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <functional>

namespace atlasgs {

// Max relative error between autograd and central finite differences of a scalar function of x
// (run it in double). Fails the calling test if the gradient is zero everywhere, since a zero
// gradient would hide a wrong one.
inline double GradientError(const std::function<torch::Tensor(const torch::Tensor&)>& fn, torch::Tensor x,
                            double eps = 1e-6) {
  x = x.detach().clone().requires_grad_(true);
  fn(x).backward();
  const torch::Tensor analytic = x.grad().defined() ? x.grad().clone() : torch::zeros_like(x);
  torch::Tensor numeric = torch::zeros_like(x);
  torch::NoGradGuard no_grad;
  auto flat = x.view(-1);
  auto num = numeric.view(-1);
  for (int64_t i = 0; i < flat.size(0); ++i) {
    const double v = flat[i].item<double>();
    flat[i] = v + eps;
    const double fp = fn(x).item<double>();
    flat[i] = v - eps;
    const double fm = fn(x).item<double>();
    flat[i] = v;
    num[i] = (fp - fm) / (2 * eps);
  }
  const double scale = numeric.abs().max().item<double>();
  EXPECT_GT(scale, 1e-6) << "gradient is zero: the test would not see a wrong one";
  return (analytic - numeric).abs().max().item<double>() / std::max(scale, 1e-12);
}

}  // namespace atlasgs
