#include "atlasgs/train/losses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "atlasgs/raster/render.h"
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

// Max |x - y| relative to max |y|, asserting y is not zero everywhere.
double RelativeError(const torch::Tensor& x, const torch::Tensor& y) {
  const double scale = y.abs().max().item<double>();
  EXPECT_GT(scale, 0);
  return (x - y).abs().max().item<double>() / scale;
}

using TwoInputLoss = std::function<torch::Tensor(const torch::Tensor&, const torch::Tensor&)>;

// A fused loss of (a, b) against its torch reference: the value and both inputs' gradients (of
// 3 x the loss) within `tol`, relative.
void ExpectSameValueAndGradients(const TwoInputLoss& fused, const TwoInputLoss& reference, const torch::Tensor& a0,
                                 const torch::Tensor& b0, double tol, const std::string& what) {
  torch::Tensor a = a0.clone().requires_grad_(true), b = b0.clone().requires_grad_(true);
  torch::Tensor ra = a0.clone().requires_grad_(true), rb = b0.clone().requires_grad_(true);
  const torch::Tensor value = fused(a, b), ref = reference(ra, rb);
  (3 * value).backward();
  (3 * ref).backward();
  EXPECT_NEAR(value.item<double>(), ref.item<double>(), tol * std::abs(ref.item<double>())) << what;
  EXPECT_LT(RelativeError(a.grad(), ra.grad()), tol) << what;
  EXPECT_LT(RelativeError(b.grad(), rb.grad()), tol) << what;
}

// The torch composition Ssim replaced (separable grouped convolutions), kept as the reference.
torch::Tensor SsimTorchReference(const torch::Tensor& image, const torch::Tensor& target) {
  namespace F = torch::nn::functional;
  const int64_t c = image.size(2);
  torch::Tensor g = torch::arange(11, torch::TensorOptions().dtype(torch::kFloat64)) - 5;
  g = torch::exp(-(g * g) / (2 * 1.5 * 1.5));
  g = (g / g.sum()).to(image.scalar_type());
  const torch::Tensor wx = g.view({1, 1, 1, 11}).expand({c, 1, 1, 11}).contiguous();
  const torch::Tensor wy = g.view({1, 1, 11, 1}).expand({c, 1, 11, 1}).contiguous();
  auto filt = [&](const torch::Tensor& x) {
    const torch::Tensor h = F::conv2d(x, wx, F::Conv2dFuncOptions().padding({0, 5}).groups(c));
    return F::conv2d(h, wy, F::Conv2dFuncOptions().padding({5, 0}).groups(c));
  };
  const torch::Tensor x = image.permute({2, 0, 1}).unsqueeze(0), y = target.permute({2, 0, 1}).unsqueeze(0);
  const torch::Tensor mu_x = filt(x), mu_y = filt(y);
  const torch::Tensor sxx = filt(x * x) - mu_x * mu_x, syy = filt(y * y) - mu_y * mu_y;
  const torch::Tensor sxy = filt(x * y) - mu_x * mu_y;
  const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  return (((2 * mu_x * mu_y + c1) * (2 * sxy + c2)) / ((mu_x * mu_x + mu_y * mu_y + c1) * (sxx + syy + c2))).mean();
}

TEST(Losses, SsimMatchesTheTorchCompositionInValueAndGradients) {
  torch::manual_seed(3);
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    // Odd sizes, smaller than the window in one direction; a target that is a noisy copy.
    for (const auto& size : {std::vector<int64_t>{37, 29, 3}, std::vector<int64_t>{7, 40, 4}}) {
      const torch::Tensor base = torch::rand(size, torch::TensorOptions().dtype(dtype));
      const torch::Tensor noisy = (base + 0.2 * torch::randn_like(base)).clamp(0, 1);
      ExpectSameValueAndGradients(Ssim, SsimTorchReference, base, noisy, dtype == torch::kFloat32 ? 1e-5 : 1e-12,
                                  "size " + std::to_string(size[0]));
    }
  }
  // Without a gradient wanted on the target only the image gets one.
  const torch::Tensor c = torch::rand({12, 13, 3}, kD).requires_grad_(true), d = torch::rand({12, 13, 3}, kD);
  Ssim(c, d).backward();
  EXPECT_TRUE(c.grad().defined());
  EXPECT_LT(GradientError([&](const torch::Tensor& t) { return Ssim(c.detach(), t); }, d), 1e-6);
}

TEST(Losses, SemanticLossMatchesTheTorchComposition) {
  torch::manual_seed(4);
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const auto o = torch::TensorOptions().dtype(dtype);
    // Some channels at 0 and 1 exercise the clamp (no gradient outside its range).
    torch::Tensor sem = torch::rand({23, 17, 4}, o);
    sem.index_put_({torch::indexing::Slice(0, 3), torch::indexing::Slice(), 0}, 0.0);
    sem.index_put_({torch::indexing::Slice(3, 5), torch::indexing::Slice(), 1}, 1.0);
    torch::Tensor target = torch::softmax(torch::randn({23, 17, 4}, o), -1);
    // One-hot and partly zero rows, as quantised pseudo-labels have (the loss skips their zero terms).
    target.index_put_({torch::indexing::Slice(5, 9)}, torch::tensor({0.0, 0.0, 1.0, 0.0}, o));
    target.index_put_({torch::indexing::Slice(9, 11)}, torch::tensor({0.25, 0.0, 0.75, 0.0}, o));
    const torch::Tensor conf = torch::rand({23, 17}, o);
    torch::Tensor a = sem.clone().requires_grad_(true), b = sem.clone().requires_grad_(true);
    const torch::Tensor fused = SemanticLoss(a, target, conf);
    const torch::Tensor logits = torch::log(b.clamp(1e-6, 1 - 1e-6));
    const torch::Tensor ref = ((-(target * torch::log_softmax(logits, -1)).sum(-1)) * conf).mean();
    (2 * fused).backward();
    (2 * ref).backward();
    const double tol = dtype == torch::kFloat32 ? 1e-5 : 1e-12;
    EXPECT_NEAR(fused.item<double>(), ref.item<double>(), tol * ref.item<double>());
    ASSERT_GT(b.grad().abs().max().item<double>(), 0);
    EXPECT_LT((a.grad() - b.grad()).abs().max().item<double>(), tol * b.grad().abs().max().item<double>());
  }
}

// The torch compositions DepthToNormal and MeanCosineDistance replaced, kept as references.
torch::Tensor DepthToNormalTorchReference(const torch::Tensor& depth, const Intrinsics& k) {
  namespace F = torch::nn::functional;
  const int64_t h = depth.size(0), w = depth.size(1);
  const torch::Tensor xs = (torch::arange(w, depth.options()) + 0.5 - k.cx) / k.fx;
  const torch::Tensor ys = (torch::arange(h, depth.options()) + 0.5 - k.cy) / k.fy;
  const torch::Tensor pts = torch::stack({depth * xs.unsqueeze(0), depth * ys.unsqueeze(1), depth}, -1);
  const torch::Tensor dy = pts.slice(0, 2).slice(1, 1, -1) - pts.slice(0, 0, -2).slice(1, 1, -1);
  const torch::Tensor dx = pts.slice(0, 1, -1).slice(1, 2) - pts.slice(0, 1, -1).slice(1, 0, -2);
  const torch::Tensor n = F::normalize(torch::cross(dy, dx, -1), F::NormalizeFuncOptions().dim(-1));
  return F::pad(n.permute({2, 0, 1}), F::PadFuncOptions({1, 1, 1, 1})).permute({1, 2, 0});
}

torch::Tensor MeanCosineDistanceTorchReference(const torch::Tensor& a, const torch::Tensor& b) {
  return (1 - (a * b).sum(-1) / (a.norm(2, -1) * b.norm(2, -1)).clamp_min(1e-8)).mean();
}

TEST(Losses, DepthToNormalMatchesTheTorchCompositionInValueAndGradient) {
  torch::manual_seed(5);
  Intrinsics k;
  k.width = 23, k.height = 17, k.fx = 20, k.fy = 22, k.cx = 11.3, k.cy = 8.1;
  for (const auto dtype : {torch::kFloat32, torch::kFloat64})
    for (const bool hole : {false, true}) {
      const auto o = torch::TensorOptions().dtype(dtype);
      // A slanted plane with noise; with a hole (zero depth) its zero cross products take the clamp's
      // branch, whose large gradients dominate the comparison, so it runs apart.
      torch::Tensor depth = 2 + 0.05 * torch::arange(23, o).unsqueeze(0) + 0.1 * torch::rand({17, 23}, o);
      if (hole) depth.index_put_({torch::indexing::Slice(0, 4), torch::indexing::Slice(0, 5)}, 0.0);
      const torch::Tensor weights = torch::randn({17, 23, 3}, o);
      torch::Tensor a = depth.clone().requires_grad_(true), b = depth.clone().requires_grad_(true);
      const torch::Tensor fused = DepthToNormal(a, k), ref = DepthToNormalTorchReference(b, k);
      (fused * weights).sum().backward();
      (ref * weights).sum().backward();
      const bool f32 = dtype == torch::kFloat32;
      EXPECT_LT(RelativeError(fused, ref), f32 ? 1e-5 : 1e-12) << "hole " << hole;
      EXPECT_LT(RelativeError(a.grad(), b.grad()), f32 ? 1e-4 : 1e-10) << "hole " << hole;
    }
}

TEST(Losses, MeanCosineDistanceMatchesTheTorchCompositionInValueAndGradients) {
  torch::manual_seed(6);
  for (const auto dtype : {torch::kFloat32, torch::kFloat64})
    for (const bool zeros : {false, true}) {
      const auto o = torch::TensorOptions().dtype(dtype);
      torch::Tensor u = torch::randn({9, 11, 3}, o), v = torch::randn({9, 11, 3}, o);
      if (zeros) u.index_put_({0}, 0.0);  // zero vectors: the clamp's branch (large gradients, apart)
      ExpectSameValueAndGradients(MeanCosineDistance, MeanCosineDistanceTorchReference, u, v,
                                  dtype == torch::kFloat32 ? 1e-5 : 1e-12, zeros ? "zeros" : "no zeros");
    }
}

// The torch composition MeanAbsoluteError replaced, with equal elements (abs's zero gradient):
// large enough (2 x 80 x 60 x 3) for the backward's parallel split.
TEST(Losses, MeanAbsoluteErrorMatchesTheTorchCompositionInValueAndGradients) {
  torch::manual_seed(12);
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const auto o = torch::TensorOptions().dtype(dtype);
    torch::Tensor a = torch::randn({2, 80, 60, 3}, o), b = torch::randn({2, 80, 60, 3}, o);
    b.index_put_({0, 0}, a.index({0, 0}));
    ExpectSameValueAndGradients(
        MeanAbsoluteError, [](const torch::Tensor& x, const torch::Tensor& y) { return (x - y).abs().mean(); }, a, b,
        dtype == torch::kFloat32 ? 1e-5 : 1e-12, "mean absolute error");
  }
}

// The torch compositions the fused normalisations replaced, kept as references.
torch::Tensor NormalizeRenderedNormalTorchReference(const torch::Tensor& n) { return n / (n.norm(2, -1, true) + 1e-5); }
torch::Tensor NormalizeRenderedSemanticsTorchReference(const torch::Tensor& s) {
  return s / s.abs().sum(-1, true).clamp_min(1e-8);
}

TEST(Losses, RenderedNormalisationsMatchTheTorchCompositionsInValueAndGradients) {
  torch::manual_seed(5);
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const auto opts = torch::TensorOptions().dtype(dtype);
    for (const int64_t k : {int64_t{3}, int64_t{4}}) {
      // Rows of mixed signs, a zero row (background) and a row below the L1 clamp.
      torch::Tensor x = torch::randn({9, 7, k}, opts);
      x[0][0] = torch::zeros({k}, opts);
      x[1][2] = torch::full({k}, 1e-10, opts);
      const torch::Tensor weights = torch::randn({9, 7, k}, opts);
      auto fused = k == 3 ? NormalizeRenderedNormal : NormalizeRenderedSemantics;
      auto reference = k == 3 ? NormalizeRenderedNormalTorchReference : NormalizeRenderedSemanticsTorchReference;
      const torch::Tensor a = x.clone().requires_grad_(true), b = x.clone().requires_grad_(true);
      const torch::Tensor ya = fused(a), yb = reference(b);
      const double tol = dtype == torch::kFloat32 ? 1e-6 : 1e-14;
      EXPECT_LT(RelativeError(ya.detach(), yb.detach()), tol) << "k " << k;
      (ya * weights).sum().backward();
      (yb * weights).sum().backward();
      EXPECT_LT(RelativeError(a.grad(), b.grad()), 10 * tol) << "k " << k;
      if (dtype == torch::kFloat64) {  // finite differences away from the zero and the clamped rows
        const torch::Tensor w = weights.slice(0, 1, 4).slice(1, 3, 7);
        EXPECT_LT(GradientError([&](const torch::Tensor& t) { return (fused(t) * w).sum(); },
                                x.slice(0, 1, 4).slice(1, 3, 7).clone(), 1e-6),
                  1e-6)
            << "k " << k;
      }
    }
  }
}

// The torch composition ScaleShiftInvariantDepthLoss replaced, kept as the reference.
torch::Tensor DepthLossTorchReference(const torch::Tensor& depth, const torch::Tensor& target,
                                      const torch::Tensor& mask_in, double alpha = 0.5, int scales = 4) {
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

// The fused depth loss against the torch composition at a training-like size: value and gradient,
// in double and in float, with a masked-out block and scattered invalid pixels.
TEST(Losses, DepthLossMatchesTheTorchComposition) {
  torch::manual_seed(4);
  const int h = 90, w = 75;
  for (const auto dtype : {torch::kFloat64, torch::kFloat32}) {
    const auto opts = torch::TensorOptions().dtype(dtype);
    const torch::Tensor target = 1 + 3 * torch::rand({h, w}, opts);
    const torch::Tensor depth0 = 0.4 * target + 0.7 + 0.05 * torch::randn({h, w}, opts);
    torch::Tensor mask = torch::rand({h, w}) > 0.15;
    mask.slice(0, 20, 40).slice(1, 10, 30).fill_(false);
    torch::Tensor a = depth0.clone().requires_grad_(true), b = depth0.clone().requires_grad_(true);
    const torch::Tensor fused = ScaleShiftInvariantDepthLoss(a, target, mask);
    const torch::Tensor ref = DepthLossTorchReference(b, target, mask);
    (3 * fused).backward();
    (3 * ref).backward();
    const double tol = dtype == torch::kFloat64 ? 1e-9 : 1e-4;
    EXPECT_NEAR(fused.item<double>(), ref.item<double>(), tol * std::abs(ref.item<double>())) << dtype;
    EXPECT_LT(RelativeError(a.grad(), b.grad()), tol) << dtype;
    EXPECT_EQ(a.grad().masked_select(~mask).abs().max().item<double>(), 0.0) << dtype;
  }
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

// Two large surfels in front of the camera tilted +0.3 and -0.3 rad about the y axis, the front one
// blending with weight 0.6 and the back one 0.24, against a depth normal facing the camera. The
// normalised term only asks the blend to face the camera, so it tilts the back surfel further to
// cancel the front one; the per-surfel term turns both towards the surface normal.
TEST(Losses, PerSurfelNormalConsistencyTurnsEachSurfelNotOnlyTheBlend) {
  Camera camera;
  camera.intrinsics = {24, 24, 24.0, 24.0, 11.5, 11.5};
  const torch::Tensor surface = torch::tensor({0.0, 0.0, -1.0}, kD).expand({24, 24, 3});
  auto loss = [&](double tilt_front, double tilt_back, bool per_surfel) {
    const torch::Tensor quats = torch::tensor({std::cos(tilt_front / 2), 0.0, std::sin(tilt_front / 2), 0.0,
                                               std::cos(tilt_back / 2), 0.0, std::sin(tilt_back / 2), 0.0}, kD)
                                    .view({2, 4});
    const SurfelTensors s{torch::tensor({0.0, 0.0, 2.0, 0.0, 0.0, 2.1}, kD).view({2, 3}),
                          torch::full({2, 2}, 0.8, kD), quats, torch::full({2}, 0.6, kD),
                          torch::full({2, 3}, 0.5, kD), torch::Tensor()};
    RasterSettings settings;
    settings.num_threads = 1;
    const RenderOutput out = RenderSurfels(s, camera, settings);
    return (per_surfel ? PerSurfelNormalConsistencyLoss(out.normal, surface, out.alpha)
                       : NormalConsistencyLoss(NormalizeRenderedNormal(out.normal), surface))
        .item<double>();
  };
  const double t = 0.3, h = 1e-4;
  for (bool per_surfel : {false, true}) {
    SCOPED_TRACE(per_surfel ? "per surfel" : "normalised");
    const double d_front = (loss(t + h, -t, per_surfel) - loss(t - h, -t, per_surfel)) / (2 * h);
    const double d_back = (loss(t, -t + h, per_surfel) - loss(t, -t - h, per_surfel)) / (2 * h);
    EXPECT_GT(d_front, 1e-3);  // the front surfel's tilt lowers the loss when reduced in both forms
    if (per_surfel)
      EXPECT_LT(d_back, -1e-3);  // ... and the back one's towards 0 too
    else
      EXPECT_GT(d_back, 1e-3);   // the blend is fixed by tilting the back surfel further
  }
}

TEST(Losses, PsnrVariants) {
  torch::Tensor a = torch::zeros({4, 4, 3}), b = torch::zeros({4, 4, 3});
  b.select(2, 0).fill_(0.1f);  // MSE 0.01 in channel 0 only
  EXPECT_NEAR(Psnr(a, b), 10 * std::log10(1 / (0.01 / 3)), 1e-4);
  EXPECT_GT(PsnrPerChannelMean(a, b), 100.0);  // two perfect channels dominate the per-channel mean
}

}  // namespace
}  // namespace atlasgs
