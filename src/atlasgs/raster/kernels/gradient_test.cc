// Backward of the tile rasterizer against fourth-order central finite differences, in double, for every input
// and every output channel. Parameters whose perturbation changes a discrete decision of the
// forward (support, branch, clamp, stop, median, culling; see RasterSignature) are skipped, never
// given a looser tolerance.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <random>

#include "atlasgs/raster/kernels/rasterizer.h"
#include "atlasgs/raster/raster_test_util.h"
#include "atlasgs/raster/reference_rasterizer.h"
#include "atlasgs/raster/synthetic_surfels.h"

namespace atlasgs {
namespace {

using raster_kernels::ImageGrads;
using raster_kernels::KernelOptions;
using raster_kernels::SurfelGrads;
using raster_kernels::TileRasterizer;
constexpr int kChannels = ImageSet<double>::kNumChannels;

struct Problem {
  Camera camera;
  double background[3] = {0.3, 0.6, 0.1};
  KernelOptions opt;
  std::vector<double> weights[kChannels];  // dL/d(channel)

  Problem(int w, int h, uint64_t seed) : camera(TestCamera(w, h, 0.43 * w, 0.57 * h)) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (int c = 0; c < kChannels; ++c) {
      weights[c].resize(size_t(w) * h * ImageSet<double>::kChannelSizes[c]);
      for (double& x : weights[c]) x = unit(rng);
    }
  }

  // Per-channel losses sum_p weights * out; abs_sums (optional): sum_p |weights * out|, the scale
  // of the rounding error of the loss.
  std::array<double, kChannels> Losses(const SurfelSet& set,
                                       std::array<double, kChannels>* abs_sums = nullptr) const {
    const auto& k = camera.intrinsics;
    ImageSet<double> img(k.width, k.height, set.count);
    TileRasterizer<double> r;
    r.Forward(set.As<double>().View(set.count), ToCameraParams<double>(camera, background), opt,
              img.View(), nullptr);
    std::array<double, kChannels> loss{}, abs_sum{};
    for (int c = 0; c < kChannels; ++c)
      for (size_t p = 0; p < img.channels[c].size(); ++p) {
        loss[c] += weights[c][p] * img.channels[c][p];
        abs_sum[c] += std::abs(weights[c][p] * img.channels[c][p]);
      }
    if (abs_sums) *abs_sums = abs_sum;
    return loss;
  }

  RasterSignature Signature(const SurfelSet& set) const {
    const auto& k = camera.intrinsics;
    ImageSet<double> img(k.width, k.height, set.count);
    RasterSignature sig;
    ReferenceRasterize<double>(set.As<double>().View(set.count),
                               ToCameraParams<double>(camera, background), opt, img.View(), nullptr,
                               &sig);
    return sig;
  }

  // Analytic gradients of the loss of `channel`.
  SurfelSet Gradients(const SurfelSet& set, int channel, std::vector<double>* grad2d = nullptr) const {
    const auto& k = camera.intrinsics;
    ImageSet<double> img(k.width, k.height, set.count);
    TileRasterizer<double> r;
    r.Forward(set.As<double>().View(set.count), ToCameraParams<double>(camera, background), opt,
              img.View(), nullptr);
    const double* w[kChannels] = {};
    w[channel] = weights[channel].data();
    const ImageGrads<double> g{w[0], w[1], w[2], w[3], w[4], w[5], w[6]};
    SurfelSet out;
    out.Resize(set.count);
    std::vector<double> g2d(2 * set.count);
    r.Backward(g, {out.means.data(), out.scales.data(), out.quats.data(), out.opacities.data(),
                   out.colors.data(), out.semantics.data(), g2d.data()});
    if (grad2d) *grad2d = g2d;
    return out;
  }
};

std::vector<double>* Field(SurfelSet& s, int f) {
  std::vector<double>* fields[6] = {&s.means, &s.scales, &s.quats, &s.opacities, &s.colors, &s.semantics};
  return fields[f];
}
constexpr const char* kFieldNames[6] = {"means", "scales", "quats", "opacities", "colors", "semantics"};

// Fourth-order central differences, (8 (f(x+e) - f(x-e)) - (f(x+2e) - f(x-2e))) / 12e: the
// truncation error is O(e^4), so e can be 1e-5 and the rounding noise of the difference (which
// grows as 1/e) is ten times smaller than a second-order difference's at the 1e-6 it needs. The
// distortion channel needs that: its per-pixel sums cancel, so the forward's rounding error is
// well above 10 ulp of the sum of |terms| that the noise floor below assumes.
void CheckAgainstFiniteDifferences(const Problem& problem, const SurfelSet& set, int max_skipped_percent) {
  const double eps = std::getenv("ATLASGS_FD_EPS") ? std::atof(std::getenv("ATLASGS_FD_EPS")) : 1e-5;
  SurfelSet analytic[kChannels];
  for (int c = 0; c < kChannels; ++c) analytic[c] = problem.Gradients(set, c);
  const RasterSignature base = problem.Signature(set);
  int checked = 0, skipped = 0;
  double worst[kChannels] = {};
  for (int f = 0; f < 6; ++f) {
    SurfelSet probe = set;
    const size_t size = Field(probe, f)->size();
    // Scale of the gradients of this field and channel, for the floor of the relative error.
    double scale[kChannels] = {};
    for (int c = 0; c < kChannels; ++c)
      for (double g : *Field(analytic[c], f)) scale[c] = std::max(scale[c], std::abs(g));
    for (size_t k = 0; k < size; ++k) {
      double& x = (*Field(probe, f))[k];
      const double x0 = x;
      std::array<double, kChannels> loss[4], abs_sum[4];  // at x0 + 2e, x0 + e, x0 - e, x0 - 2e
      bool same_decisions = true;
      const double steps[4] = {2 * eps, eps, -eps, -2 * eps};
      for (int j = 0; j < 4; ++j) {
        x = x0 + steps[j];
        same_decisions = same_decisions && problem.Signature(probe) == base;
        loss[j] = problem.Losses(probe, &abs_sum[j]);
      }
      x = x0;
      if (!same_decisions) {
        ++skipped;
        continue;
      }
      ++checked;
      for (int c = 0; c < kChannels; ++c) {
        const double fd = (8 * (loss[1][c] - loss[2][c]) - (loss[0][c] - loss[3][c])) / (12 * eps);
        const double an = (*Field(analytic[c], f))[k];
        // Relative error, with a floor at 1e-3 of the largest gradient of this field/channel so
        // that components that are ~0 are compared in absolute terms, plus the rounding noise of
        // the difference quotient (10 ulp of the sum of |terms| of each loss, weighted as in fd).
        const double denom = std::max({std::abs(an), 1e-3 * scale[c], 1e-300});
        const double noise =
            10 * 2.2e-16 * (8 * (abs_sum[1][c] + abs_sum[2][c]) + abs_sum[0][c] + abs_sum[3][c]) / (12 * eps);
        const double rel = std::max(0.0, std::abs(fd - an) - noise) / denom;
        worst[c] = std::max(worst[c], rel);
        EXPECT_LE(rel, 1e-5) << kFieldNames[f] << "[" << k << "] channel "
                             << ImageSet<double>::kChannelNames[c] << ": fd " << fd << " analytic " << an;
      }
    }
  }
  for (int c = 0; c < kChannels; ++c)
    std::cout << "  " << ImageSet<double>::kChannelNames[c] << ": worst relative error " << worst[c] << "\n";
  std::cout << "  checked " << checked << " parameters, skipped " << skipped << " near a switch\n";
  EXPECT_GT(checked, 0);
  EXPECT_LE(skipped * 100, max_skipped_percent * (checked + skipped));
}

TEST(RasterGradients, MatchFiniteDifferencesAllChannels) {
  for (uint64_t seed : {31, 32}) {
    Problem problem(32, 32, seed);
    problem.opt.detach_semantics = false;  // the exact derivative, semantics included
    const SurfelSet set = RandomSurfels(24, problem.camera, seed);
    CheckAgainstFiniteDifferences(problem, set, 15);
  }
}

TEST(RasterGradients, MatchFiniteDifferencesWithoutTightBoxOrLowPass) {
  Problem problem(30, 26, 41);
  problem.opt.detach_semantics = false;
  problem.opt.tight_bbox = false;
  const SurfelSet set = RandomSurfels(20, problem.camera, 41);
  CheckAgainstFiniteDifferences(problem, set, 15);
  problem.opt.low_pass_filter = false;
  CheckAgainstFiniteDifferences(problem, set, 15);
}

// The scenes of MatchFiniteDifferencesAllChannels (the default, clamped depth) with the low-pass
// branch's other depths: e0ed020's intersection and the centre's.
TEST(RasterGradients, MatchFiniteDifferencesWithTheOtherLowPassDepths) {
  for (const auto mode : {raster_kernels::LowPassDepth::kIntersection, raster_kernels::LowPassDepth::kCentre}) {
    for (uint64_t seed : {31, 32}) {
      Problem problem(32, 32, seed);
      problem.opt.detach_semantics = false;
      problem.opt.low_pass_depth = mode;
      const SurfelSet set = RandomSurfels(24, problem.camera, seed);
      CheckAgainstFiniteDifferences(problem, set, 15);
    }
  }
}

// The scenes of MatchFiniteDifferencesAllChannels have low-pass pixels whose intersection lies
// beyond the clamp's disk, so the clamp's own derivative (through |(u, v)|) is checked there: the
// three depths render different depth maps on them.
TEST(RasterGradients, TheFiniteDifferenceScenesExerciseTheClampedDepth) {
  using raster_kernels::LowPassDepth;
  for (uint64_t seed : {31, 32}) {
    Problem problem(32, 32, seed);
    const SurfelSet set = RandomSurfels(24, problem.camera, seed);
    const int depth_channel = 1;
    ASSERT_STREQ(ImageSet<double>::kChannelNames[depth_channel], "depth_sum");
    double depth[3];
    int m = 0;
    for (const auto mode : {LowPassDepth::kIntersection, LowPassDepth::kCentre, LowPassDepth::kClamped}) {
      problem.opt.low_pass_depth = mode;
      depth[m++] = problem.Losses(set)[depth_channel];
    }
    EXPECT_GT(std::abs(depth[2] - depth[0]), 1e-6 * std::abs(depth[0])) << "seed " << seed;
    EXPECT_GT(std::abs(depth[2] - depth[1]), 1e-6 * std::abs(depth[1])) << "seed " << seed;
  }
}

TEST(RasterGradients, MatchFiniteDifferencesWithClampAndEarlyStop) {
  Problem problem(24, 24, 51);
  problem.opt.detach_semantics = false;
  RandomSurfelOptions ro;
  ro.min_opacity = 0.9;
  ro.max_opacity = 0.999;  // some alphas clamp at 0.99
  ro.min_scale = 0.2;
  const SurfelSet set = RandomSurfels(30, problem.camera, 51, ro);
  CheckAgainstFiniteDifferences(problem, set, 25);
}

TEST(RasterGradients, DetachedSemanticsReachOnlySemantics) {
  Problem problem(32, 32, 61);
  ASSERT_TRUE(problem.opt.detach_semantics);  // the default
  const SurfelSet set = RandomSurfels(30, problem.camera, 61);
  const int semantics_channel = 6;
  const SurfelSet g = problem.Gradients(set, semantics_channel);
  for (int f = 0; f < 4; ++f)
    for (double x : *Field(const_cast<SurfelSet&>(g), f)) ASSERT_EQ(x, 0.0) << kFieldNames[f];
  double sem_norm = 0;
  for (double x : g.semantics) sem_norm += x * x;
  EXPECT_GT(sem_norm, 0);
  // Without detaching, the same loss moves the geometry.
  problem.opt.detach_semantics = false;
  const SurfelSet g2 = problem.Gradients(set, semantics_channel);
  double opacity_norm = 0;
  for (double x : g2.opacities) opacity_norm += x * x;
  EXPECT_GT(opacity_norm, 0);
  // Other channels are unaffected by the flag.
  problem.opt.detach_semantics = true;
  const SurfelSet c1 = problem.Gradients(set, 0);
  problem.opt.detach_semantics = false;
  const SurfelSet c2 = problem.Gradients(set, 0);
  EXPECT_EQ(c1.means, c2.means);
}

// grad2d = dL/dTu.z Tw.z W/2: with the low-pass filter off, moving the centre by delta along
// the camera x axis changes only Tu.z (by fx delta), so dL/d(delta) = grad2d / (Tw.z W/2) * fx.
TEST(RasterGradients, GrowthStatisticIsNdcCentreGradient) {
  Problem problem(32, 32, 71);
  problem.opt.low_pass_filter = false;
  const SurfelSet set = RandomSurfels(20, problem.camera, 71);
  std::vector<double> g2d;
  problem.Gradients(set, 0, &g2d);
  const Eigen::Matrix3d r = problem.camera.cam_from_world.rotation;
  const auto& k = problem.camera.intrinsics;
  const RasterSignature base = problem.Signature(set);
  int checked = 0;
  for (int64_t i = 0; i < set.count; ++i) {
    const Eigen::Vector3d mean(set.means[3 * i], set.means[3 * i + 1], set.means[3 * i + 2]);
    const double depth = (problem.camera.cam_from_world * mean).z();
    for (int axis = 0; axis < 2; ++axis) {
      const Eigen::Vector3d dir = r.row(axis).transpose();  // camera axis in world
      const double eps = 1e-6;
      SurfelSet p = set, m = set;
      for (int c = 0; c < 3; ++c) p.means[3 * i + c] += eps * dir[c], m.means[3 * i + c] -= eps * dir[c];
      if (!(problem.Signature(p) == base) || !(problem.Signature(m) == base)) continue;
      const double fd = (problem.Losses(p)[0] - problem.Losses(m)[0]) / (2 * eps);
      const double f = axis == 0 ? k.fx : k.fy, size = axis == 0 ? k.width : k.height;
      const double expected = fd / f * depth * size / 2;
      EXPECT_NEAR(g2d[2 * i + axis], expected, 1e-5 * std::max(1.0, std::abs(expected))) << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, 20);
}

}  // namespace
}  // namespace atlasgs
