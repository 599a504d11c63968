// RenderSurfels / the autograd Function: gradients through torch against finite differences
// (gradcheck-style, double), detach_semantics, dtype handling and settings validation.
#include "atlasgs/raster/render.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>

#include "atlasgs/raster/raster_test_util.h"
#include "atlasgs/raster/reference_rasterizer.h"
#include "atlasgs/raster/synthetic_surfels.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

SurfelTensors ToTensors(const SurfelSet& set, torch::ScalarType dtype, bool requires_grad) {
  auto make = [&](const std::vector<double>& v, std::vector<int64_t> shape) {
    return torch::tensor(v, torch::kFloat64).reshape(shape).to(dtype).requires_grad_(requires_grad);
  };
  const int64_t n = set.count;
  return {make(set.means, {n, 3}),     make(set.scales, {n, 2}), make(set.quats, {n, 4}),
          make(set.opacities, {n, 1}), make(set.colors, {n, 3}), make(set.semantics, {n, 4})};
}

// A scalar loss touching every output channel.
torch::Tensor Loss(const RenderOutput& out, const std::vector<torch::Tensor>& w) {
  return (out.color * w[0]).sum() + (out.depth_sum * w[1]).sum() + (out.alpha * w[2]).sum() +
         (out.normal * w[3]).sum() + (out.median_depth * w[4]).sum() + (out.distortion * w[5]).sum() +
         (out.semantics * w[6]).sum();
}

std::vector<torch::Tensor> Weights(int h, int w) {
  torch::manual_seed(5);
  auto o = torch::TensorOptions().dtype(torch::kFloat64);
  return {torch::rand({h, w, 3}, o) - 0.5, torch::rand({h, w}, o) - 0.5, torch::rand({h, w}, o) - 0.5,
          torch::rand({h, w, 3}, o) - 0.5, torch::rand({h, w}, o) - 0.5, torch::rand({h, w}, o) - 0.5,
          torch::rand({h, w, 4}, o) - 0.5};
}

TEST(RenderSurfels, AutogradMatchesFiniteDifferences) {
  const Camera camera = TestCamera(28, 24, 13.0, 12.5);
  const SurfelSet set = RandomSurfels(16, camera, 7);
  RasterSettings settings;
  settings.detach_semantics = false;
  settings.background = {0.1, 0.2, 0.3};
  const auto w = Weights(24, 28);
  SurfelTensors s = ToTensors(set, torch::kFloat64, true);
  RenderOutput out = RenderSurfels(s, camera, settings);
  Loss(out, w).backward();
  ASSERT_TRUE(out.means2d.grad().defined());
  EXPECT_EQ(out.radii.scalar_type(), torch::kInt32);
  const torch::Tensor* inputs[6] = {&s.means, &s.scales, &s.quats, &s.opacities, &s.colors, &s.semantics};
  // The reference signature tells when a perturbation crosses a switch.
  auto signature = [&](const SurfelTensors& t) {
    SurfelSet copy = set;
    auto fill = [](const torch::Tensor& x, std::vector<double>& v) {
      auto c = x.detach().contiguous();
      v.assign(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
    };
    fill(t.means, copy.means), fill(t.scales, copy.scales), fill(t.quats, copy.quats);
    fill(t.opacities, copy.opacities), fill(t.colors, copy.colors), fill(t.semantics, copy.semantics);
    ImageSet<double> img(28, 24, set.count);
    RasterSignature sig;
    raster_kernels::KernelOptions opt;
    opt.detach_semantics = false;
    ReferenceRasterize<double>(copy.As<double>().View(set.count), ToCameraParams<double>(camera),
                               opt, img.View(), nullptr, &sig);
    return sig;
  };
  SurfelTensors base = ToTensors(set, torch::kFloat64, false);
  const RasterSignature base_sig = signature(base);
  int checked = 0, skipped = 0;
  torch::NoGradGuard no_grad;
  for (int f = 0; f < 6; ++f) {
    const torch::Tensor grad = inputs[f]->grad().reshape({-1});
    const double scale = grad.abs().max().item<double>();
    SurfelTensors probe = ToTensors(set, torch::kFloat64, false);
    torch::Tensor* field[6] = {&probe.means, &probe.scales, &probe.quats, &probe.opacities, &probe.colors,
                               &probe.semantics};
    torch::Tensor flat = field[f]->view({-1});
    for (int64_t k = 0; k < flat.numel(); k += 3) {  // every third element keeps the test short
      const double x0 = flat[k].item<double>(), eps = 1e-5;
      flat[k] = x0 + eps;
      const double lp = Loss(RenderSurfels(probe, camera, settings), w).item<double>();
      const RasterSignature sp = signature(probe);
      flat[k] = x0 - eps;
      const double lm = Loss(RenderSurfels(probe, camera, settings), w).item<double>();
      const RasterSignature sm = signature(probe);
      flat[k] = x0;
      if (!(sp == base_sig) || !(sm == base_sig)) {
        ++skipped;
        continue;
      }
      ++checked;
      const double fd = (lp - lm) / (2 * eps), an = grad[k].item<double>();
      EXPECT_LE(std::abs(fd - an), 1e-5 * std::max({std::abs(an), 1e-3 * scale, 1e-12}))
          << "input " << f << " element " << k << ": fd " << fd << " autograd " << an;
    }
  }
  EXPECT_GT(checked, 50);
  EXPECT_LE(skipped * 5, checked + skipped);
}

TEST(RenderSurfels, QuaternionNormalisationIsScaleInvariant) {
  const Camera camera = TestCamera(24, 24, 12.0, 12.0);
  const SurfelSet set = RandomSurfels(12, camera, 9);
  SurfelTensors s = ToTensors(set, torch::kFloat64, true);
  RenderOutput out = RenderSurfels(s, camera);
  out.color.sum().backward();
  // L(q) = L(q / |q|): the gradient is orthogonal to q.
  const torch::Tensor dots = (s.quats.grad() * s.quats.detach()).sum(1);
  EXPECT_LT(dots.abs().max().item<double>(), 1e-10);
  SurfelTensors t = ToTensors(set, torch::kFloat64, false);
  t.quats = t.quats * 3.0;
  const RenderOutput out2 = RenderSurfels(t, camera);
  EXPECT_TRUE(torch::allclose(out.color, out2.color, 1e-12, 1e-12));
}

TEST(RenderSurfels, DetachedSemanticsGiveZeroGeometryGradients) {
  const Camera camera = TestCamera(32, 32, 15.0, 17.0);
  const SurfelSet set = RandomSurfels(30, camera, 10);
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    SurfelTensors s = ToTensors(set, dtype, true);
    RenderOutput out = RenderSurfels(s, camera);  // detach_semantics defaults to true
    const torch::Tensor sem = out.semantics / (out.semantics.sum(-1, true) + 1e-8);
    (-(sem.clamp(1e-6, 1 - 1e-6).log() * 0.25).sum()).backward();
    for (const torch::Tensor* t : {&s.means, &s.scales, &s.quats, &s.opacities}) {
      ASSERT_TRUE(t->grad().defined());
      EXPECT_EQ(t->grad().abs().max().item<double>(), 0.0);
    }
    EXPECT_GT(s.semantics.grad().abs().max().item<double>(), 0.0);
    EXPECT_EQ(s.colors.grad().abs().max().item<double>(), 0.0);
  }
}

TEST(RenderSurfels, FloatMatchesDouble) {
  const Camera camera = TestCamera(40, 30, 20.5, 14.0);
  const SurfelSet set = RandomSurfels(80, camera, 12);
  const RenderOutput a = RenderSurfels(ToTensors(set, torch::kFloat32, false), camera);
  const RenderOutput b = RenderSurfels(ToTensors(set, torch::kFloat64, false), camera);
  EXPECT_EQ(a.color.scalar_type(), torch::kFloat32);
  for (auto [x, y] : {std::pair{a.color, b.color}, {a.depth_sum, b.depth_sum}, {a.alpha, b.alpha},
                      {a.normal, b.normal}, {a.distortion, b.distortion}, {a.semantics, b.semantics}})
    EXPECT_LT((x.to(torch::kFloat64) - y).abs().max().item<double>(), 1e-4);
  EXPECT_FALSE(a.means2d.requires_grad());
}

// The profile counts each pass once, with the rasterizer's own pair counts, inside the window of
// the backward call, and starts afresh when taken.
TEST(RenderSurfels, ProfileTimesEachPassAndCountsItsPairs) {
  const Camera camera = TestCamera(40, 30, 20.5, 14.0);
  const SurfelSet set = RandomSurfels(60, camera, 3);
  const SurfelTensors s = ToTensors(set, torch::kFloat32, true);
  TakeRasterProfile();
  const RenderOutput out = RenderSurfels(s, camera);
  const RasterProfile forward = TakeRasterProfile();
  EXPECT_EQ(forward.forward_calls, 1);
  EXPECT_EQ(forward.backward_calls, 0);
  EXPECT_GT(forward.forward_seconds, 0);
  // Every rendered pixel with some alpha saw at least one pair.
  EXPECT_GE(forward.forward_pairs, (out.alpha > 1.0 / 255).sum().item<int64_t>());
  const auto before = RasterProfile::Clock::now();
  (out.color.sum() + out.depth_sum.sum()).backward();
  const auto after = RasterProfile::Clock::now();
  const RasterProfile backward = TakeRasterProfile();
  EXPECT_EQ(backward.forward_calls, 0);
  EXPECT_EQ(backward.backward_calls, 1);
  EXPECT_GT(backward.backward_pairs, 0);
  EXPECT_LE(backward.backward_pairs, forward.forward_pairs);
  EXPECT_GE(backward.first_backward_start, before);
  EXPECT_LE(backward.last_backward_end, after);
  EXPECT_LE(backward.backward_seconds, std::chrono::duration<double>(after - before).count());
  EXPECT_EQ(TakeRasterProfile().forward_calls + TakeRasterProfile().backward_calls, 0);
}

// Absolute geometry, not just agreement with the reference rasterizer: a dense carpet of opaque
// surfels lying in a tilted plane renders, at every covered pixel, the depth of the ray-plane
// intersection (expected and median depth) and the plane's normal.
TEST(RenderSurfels, SurfelPlaneRendersItsOwnDepthAndNormal) {
  Camera camera;
  camera.intrinsics = {64, 48, 60.0, 60.0, 31.0, 25.0};
  camera.cam_from_world = Rigid3::FromQuaternionWxyz(Eigen::Vector4d(1, 0, 0, 0), Eigen::Vector3d::Zero());
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, -1.0).normalized();  // facing the camera
  const double c = n.dot(Eigen::Vector3d(0, 0, 3));                          // plane n.x = c through z = 3
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n);
  const Eigen::Vector3d u = q * Eigen::Vector3d::UnitX(), v = q * Eigen::Vector3d::UnitY();
  std::vector<double> means, scales, quats, opacities, colors, semantics;
  const double step = 0.04;
  for (int i = -90; i <= 90; ++i)
    for (int j = -90; j <= 90; ++j) {
      const Eigen::Vector3d p = Eigen::Vector3d(0, 0, 3) + i * step * u + j * step * v;
      means.insert(means.end(), {p.x(), p.y(), p.z()});
      scales.insert(scales.end(), {step, step});
      quats.insert(quats.end(), {q.w(), q.x(), q.y(), q.z()});
      opacities.push_back(0.8);
      colors.insert(colors.end(), {0.5, 0.5, 0.5});
      semantics.insert(semantics.end(), {1, 0, 0, 0});
    }
  const int64_t count = static_cast<int64_t>(opacities.size());
  auto make = [](const std::vector<double>& x, std::vector<int64_t> shape) {
    return torch::tensor(x, torch::kFloat64).reshape(shape);
  };
  const SurfelTensors s{make(means, {count, 3}), make(scales, {count, 2}), make(quats, {count, 4}),
                        make(opacities, {count}), make(colors, {count, 3}), make(semantics, {count, 4})};
  // The surfels are ~0.8 px wide, so the low-pass filter draws many pixels. With e0ed020's
  // intersection depth every pixel gets the plane's exact depth. With the centre depth those pixels
  // blend the depths of the centres within the filter's reach (3 sqrt(2)/2 = 2.12 px), front ones
  // weighted more: an error up to the plane's depth change over that reach (measured: up to 0.8 % of
  // the depth here, where the tilted plane's depth changes 1-2 cm per pixel; docs/results.md). The
  // clamped depth of each surfel lies on the plane between its centre's and the exact one (the same
  // blend weights), so it stays within the same bound, and is exact where the intersection is within
  // the clamp's disk: its mean error over the image is below the centre depth's.
  using raster_kernels::LowPassDepth;
  double mean_error[3] = {};
  int mode_index = 0;
  for (const LowPassDepth mode : {LowPassDepth::kIntersection, LowPassDepth::kCentre, LowPassDepth::kClamped}) {
    RasterSettings settings;
    settings.low_pass_depth = mode;
    const RenderOutput out = RenderSurfels(s, camera, settings);
    const auto K = camera.intrinsics;
    int checked = 0;
    double worst = 0;
    for (int y = 0; y < K.height; ++y)
      for (int x = 0; x < K.width; ++x) {
        const double alpha = out.alpha[y][x].item<double>();
        ASSERT_GT(alpha, 0.99) << "pixel " << x << "," << y << " not covered";
        const Eigen::Vector3d ray((x + 0.5 - K.cx) / K.fx, (y + 0.5 - K.cy) / K.fy, 1.0);
        const double z = c / n.dot(ray);
        // |dz/dpixel| of the plane n.X = c along the image axes.
        const double dz_dpx = std::abs(c) / (n.dot(ray) * n.dot(ray)) * std::hypot(n.x() / K.fx, n.y() / K.fy);
        const double tolerance = mode == LowPassDepth::kIntersection ? 1e-6 * z : dz_dpx * 3 * std::sqrt(0.5);
        const double depth = out.depth_sum[y][x].item<double>() / alpha;
        worst = std::max(worst, std::abs(depth - z) / z);
        mean_error[mode_index] += std::abs(depth - z) / z / (K.width * K.height);
        EXPECT_NEAR(depth, z, tolerance) << x << "," << y;
        EXPECT_NEAR(out.median_depth[y][x].item<double>(), z, tolerance) << x << "," << y;
        Eigen::Vector3d rendered_normal(out.normal[y][x][0].item<double>(), out.normal[y][x][1].item<double>(),
                                        out.normal[y][x][2].item<double>());
        EXPECT_GT(rendered_normal.normalized().dot(n), 1 - 1e-9) << x << "," << y;
        ++checked;
      }
    std::cout << "  " << raster_kernels::LowPassDepthName(mode) << " depth: worst relative depth error " << worst << ", mean "
              << mean_error[mode_index] << "\n";
    EXPECT_EQ(checked, K.width * K.height);
    ++mode_index;
  }
  EXPECT_LT(mean_error[2], 0.1 * mean_error[1]);  // measured: 1.0e-5 against 2.0e-3 (worst 0.036 % against 0.81 %)
}

TEST(RenderSurfels, EmptySceneAndValidation) {
  const Camera camera = TestCamera(20, 10, 10.0, 5.0);
  SurfelSet set;
  set.Resize(0);
  RasterSettings settings;
  settings.background = {1, 0, 0};
  SurfelTensors s = ToTensors(set, torch::kFloat32, true);
  RenderOutput out = RenderSurfels(s, camera, settings);
  EXPECT_EQ(out.color.sizes(), (std::vector<int64_t>{10, 20, 3}));
  EXPECT_EQ(out.color.select(2, 0).min().item<float>(), 1.0f);
  out.color.sum().backward();
  EXPECT_EQ(s.means.grad().numel(), 0);
  RasterSettings bad;
  bad.near_plane = -1;
  EXPECT_THROW(bad.Validate(), Error);
  bad = RasterSettings{};
  bad.backend = "cuda";
  EXPECT_THROW(RenderSurfels(s, camera, bad), Error);
}

}  // namespace
}  // namespace atlasgs
