#include "atlasgs/train/losses.h"

#include <gtest/gtest.h>

#include <functional>

#include "atlasgs/util/gradient_check.h"

namespace atlasgs {
namespace {

const auto kD = torch::TensorOptions().dtype(torch::kFloat64);

TEST(Losses, SsimMatchesDirectWindowedFormula) {
  torch::manual_seed(0);
  const int h = 9, w = 8;
  const torch::Tensor a = torch::rand({h, w, 1}, kD), b = torch::rand({h, w, 1}, kD);
  // Direct: zero-padded Gaussian-weighted moments per pixel.
  double g[11], gs = 0;
  for (int i = 0; i < 11; ++i) gs += (g[i] = std::exp(-(i - 5) * (i - 5) / (2 * 1.5 * 1.5)));
  auto A = a.accessor<double, 3>(), B = b.accessor<double, 3>();
  double total = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double mx = 0, my = 0, mxx = 0, myy = 0, mxy = 0;
      for (int dy = -5; dy <= 5; ++dy)
        for (int dx = -5; dx <= 5; ++dx) {
          const int yy = y + dy, xx = x + dx;
          if (yy < 0 || yy >= h || xx < 0 || xx >= w) continue;
          const double wt = g[dy + 5] * g[dx + 5] / (gs * gs), u = A[yy][xx][0], v = B[yy][xx][0];
          mx += wt * u, my += wt * v, mxx += wt * u * u, myy += wt * v * v, mxy += wt * u * v;
        }
      const double c1 = 1e-4, c2 = 9e-4;
      total += ((2 * mx * my + c1) * (2 * (mxy - mx * my) + c2)) /
               ((mx * mx + my * my + c1) * (mxx - mx * mx + myy - my * my + c2));
    }
  EXPECT_NEAR(Ssim(a, b).item<double>(), total / (h * w), 1e-12);
  EXPECT_NEAR(Ssim(a, a).item<double>(), 1.0, 1e-12);
  const torch::Tensor c = torch::rand({h, w, 3}, kD), d = torch::rand({h, w, 3}, kD);
  EXPECT_NEAR(RgbLoss(c, d).item<double>(),
              0.8 * (c - d).abs().mean().item<double>() + 0.2 * (1 - Ssim(c, d).item<double>()), 1e-14);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return RgbLoss(x, d); }, c), 1e-5);
}

TEST(Losses, ScaleShiftDepthIsInvariantAndMatchesClosedForm) {
  torch::manual_seed(1);
  const int h = 12, w = 10;
  const torch::Tensor target = 1 + torch::rand({h, w}, kD) * 3;
  torch::Tensor mask = torch::rand({h, w}, kD) > 0.2;
  // Exactly affine-related prediction: zero loss.
  EXPECT_NEAR(ScaleShiftInvariantDepthLoss(0.5 * target - 0.3, target, mask).item<double>(), 0.0, 1e-12);
  // Direct evaluation for a generic prediction.
  const torch::Tensor pred = 2 + torch::rand({h, w}, kD);
  double a00 = 0, a01 = 0, a11 = 0, b0 = 0, b1 = 0;
  auto P = pred.accessor<double, 2>(), T = target.accessor<double, 2>();
  auto M = mask.accessor<bool, 2>();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (M[y][x]) a00 += P[y][x] * P[y][x], a01 += P[y][x], a11 += 1, b0 += P[y][x] * T[y][x], b1 += T[y][x];
  const double det = a00 * a11 - a01 * a01, s = (a11 * b0 - a01 * b1) / det, t = (a00 * b1 - a01 * b0) / det;
  auto r = [&](int y, int x) { return M[y][x] ? s * P[y][x] + t - T[y][x] : 0.0; };
  double data = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) data += r(y, x) * r(y, x);
  data /= 2 * a11;
  double grad = 0;
  for (int step : {1, 2, 4, 8}) {
    double sum = 0, n = 0;
    for (int y = 0; y < h; y += step)
      for (int x = 0; x < w; x += step) {
        n += M[y][x];
        if (x + step < w && M[y][x] && M[y][x + step]) sum += std::abs(r(y, x + step) - r(y, x));
        if (y + step < h && M[y][x] && M[y + step][x]) sum += std::abs(r(y + step, x) - r(y, x));
      }
    if (n > 0) grad += sum / n;
  }
  EXPECT_NEAR(ScaleShiftInvariantDepthLoss(pred, target, mask).item<double>(), data + 0.5 * grad, 1e-12);
  // Gradient flows through the closed-form (s, t).
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return ScaleShiftInvariantDepthLoss(x, target, mask); }, pred),
            1e-5);
  // Degenerate: no valid pixels.
  EXPECT_EQ(ScaleShiftInvariantDepthLoss(pred, target, torch::zeros({h, w}, torch::kBool)).item<double>(), 0.0);
}

TEST(Losses, DepthToNormalRecoversAPlane) {
  const Intrinsics k{20, 16, 18.0, 17.0, 9.3, 8.6};
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.4, -1.0).normalized();  // faces the camera
  const double d = -2.0;                                                   // plane n.X = d
  torch::Tensor depth = torch::zeros({k.height, k.width}, kD);
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) {
      const Eigen::Vector3d ray((x + 0.5 - k.cx) / k.fx, (y + 0.5 - k.cy) / k.fy, 1.0);
      depth[y][x] = d / n.dot(ray);
    }
  const torch::Tensor normals = DepthToNormal(depth, k);
  for (int y = 1; y < k.height - 1; ++y)
    for (int x = 1; x < k.width - 1; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(normals[y][x][c].item<double>(), n[c], 1e-9) << y << "," << x;
  EXPECT_EQ(normals[0][3].abs().sum().item<double>(), 0.0);
  const torch::Tensor weights = torch::arange(6 * 6 * 3, kD).reshape({6, 6, 3}) * 0.01;
  EXPECT_LT(GradientError([&](const torch::Tensor& z) { return (DepthToNormal(z, k) * weights).sum(); },
                          depth.slice(0, 0, 6).slice(1, 0, 6).clone() + 0.01 * torch::rand({6, 6}, kD)),
            1e-5);
}

TEST(Losses, NormalAndSemanticTermsMatchDirectFormulas) {
  torch::manual_seed(2);
  const torch::Tensor prior = torch::randn({5, 4, 3}, kD), rend = torch::randn({5, 4, 3}, kD);
  torch::Tensor surf = torch::randn({5, 4, 3}, kD);
  surf[0][0] = torch::zeros({3}, kD);  // border-like zero normal: cosine 0
  const torch::Tensor ru = NormalizeRenderedNormal(rend);
  double expect = 0, expect_rendered = 0, expect_surface = 0;
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 4; ++x) {
      auto cos = [&](const torch::Tensor& a, const torch::Tensor& b) {
        const double na = a[y][x].norm().item<double>(), nb = b[y][x].norm().item<double>();
        return (a[y][x] * b[y][x]).sum().item<double>() / std::max(na * nb, 1e-8);
      };
      expect += (1 - cos(prior, ru)) + (1 - cos(prior, surf));
      expect_rendered += 1 - cos(prior, ru);
      expect_surface += 1 - cos(prior, surf);
    }
  EXPECT_NEAR(NormalPriorLoss(prior, ru, surf).item<double>(), expect / 20, 1e-12);
  EXPECT_NEAR(NormalPriorLoss(prior, ru, surf, 0.25).item<double>(), (expect_rendered + 0.25 * expect_surface) / 20,
              1e-12);
  EXPECT_NEAR(NormalPriorLoss(prior, ru, surf, 0.0).item<double>(), expect_rendered / 20, 1e-12);
  EXPECT_NEAR(NormalConsistencyLoss(ru, surf).item<double>(), (1 - (ru * surf).sum(-1)).mean().item<double>(), 1e-14);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return NormalPriorLoss(prior, NormalizeRenderedNormal(x), surf); },
                          rend),
            1e-5);

  const torch::Tensor sem_sum = torch::rand({3, 3, 4}, kD) + 0.01;
  const torch::Tensor target = torch::softmax(torch::randn({3, 3, 4}, kD), -1);
  const torch::Tensor conf = torch::rand({3, 3}, kD);
  const torch::Tensor s = NormalizeRenderedSemantics(sem_sum);
  double ce = 0;
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 3; ++x) {
      double lse = 0;
      for (int c = 0; c < 4; ++c) lse += s[y][x][c].item<double>();  // exp(log s) sums to ~1
      for (int c = 0; c < 4; ++c)
        ce -= conf[y][x].item<double>() * target[y][x][c].item<double>() *
              (std::log(s[y][x][c].item<double>()) - std::log(lse));
    }
  EXPECT_NEAR(SemanticLoss(s, target, conf).item<double>(), ce / 9, 1e-12);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return SemanticLoss(NormalizeRenderedSemantics(x), target, conf); },
                          sem_sum),
            1e-5);
}

TEST(Losses, PsnrVariants) {
  torch::Tensor a = torch::zeros({4, 4, 3}), b = torch::zeros({4, 4, 3});
  b.select(2, 0).fill_(0.1f);  // MSE 0.01 in channel 0 only
  EXPECT_NEAR(Psnr(a, b), 10 * std::log10(1 / (0.01 / 3)), 1e-4);
  EXPECT_GT(PsnrPerChannelMean(a, b), 100.0);  // two perfect channels dominate the per-channel mean
}

}  // namespace
}  // namespace atlasgs
