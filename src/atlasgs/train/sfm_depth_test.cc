#include "atlasgs/train/sfm_depth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "atlasgs/util/gradient_check.h"

namespace atlasgs {
namespace {

// A 40x30 camera at the origin looking down +z at a slanted plane z = 2 + 0.02 x (pixels); the
// prior is the true depth through the inverse of z = s * prior + t.
constexpr double kScale = 1.7, kShift = -0.4;

Frame PlaneFrame() {
  Frame f;
  f.name = "plane.png";
  f.camera.intrinsics = {40, 30, 30, 30, 20, 15};
  torch::Tensor depth = torch::zeros({30, 40});
  auto d = depth.accessor<float, 2>();
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) d[y][x] = static_cast<float>(((2 + 0.02 * (x + 0.5)) - kShift) / kScale);
  f.SetDepth(depth);
  return f;
}

// The depth z = s * prior + t of the surface the frame's prior describes at pixel (x, y), from the
// prior as the frame holds it (float16): points placed there fit the affine exactly.
double SurfaceDepth(const Frame& f, double x, double y) {
  return kScale * f.Depth()[static_cast<int>(y)][static_cast<int>(x)].item<double>() + kShift;
}

Eigen::Vector3d PointAt(const Frame& f, double x, double y, double z) {
  const Intrinsics& k = f.camera.intrinsics;
  return {(x - k.cx) / k.fx * z, (y - k.cy) / k.fy * z, z};
}

TEST(SfmDepth, RecoversTheAffineDespiteOccludedAndFarPoints) {
  const Frame f = PlaneFrame();
  PointCloud cloud;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(0, 40), uy(0, 30), out(0.2, 1.0);
  for (int i = 0; i < 200; ++i) {
    const double x = ux(rng), y = uy(rng);
    const double z = SurfaceDepth(f, x, y);  // the prior is sampled at the pixel
    // 35 % are occluded (in front of the plane) or behind it: not on the surface the prior sees.
    const double off = i % 20 < 7 ? (i % 2 ? -out(rng) : out(rng)) : 0.0;
    cloud.xyz.push_back(PointAt(f, x, y, z + off));
  }
  const DepthAlignment a = FitDepthPriorToPoints(f, 0, cloud, 20);
  ASSERT_TRUE(a.ok);
  EXPECT_NEAR(a.scale, kScale, 1e-4);
  EXPECT_NEAR(a.shift, kShift, 1e-4);
  EXPECT_EQ(a.points, 200);
  EXPECT_EQ(a.inliers, 130);
  EXPECT_LT(a.rms, 1e-5);
}

// COLMAP on a plain road: 45 % of the points lie metres off, most of them in front of the surface
// (mismatches along repeated markings), the inliers are noisy. The least-squares start lands
// between the two groups; the least-median start recovers the inliers' scale and shift.
TEST(SfmDepth, RecoversTheAffineWhenNearlyHalfThePointsAreGrossOutliers) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> prior(3, 30), unit(0, 1);
  std::normal_distribution<double> noise(0, 0.01);
  std::vector<DepthSample> samples;
  for (int i = 0; i < 300; ++i) {
    const double p = prior(rng), z = kScale * p + kShift;
    const bool gross = i % 20 < 9;
    // Gross outliers: 0.25-0.6 of the true depth, or up to 3x behind for one in nine.
    const double zi = gross ? (i % 20 == 0 ? z * (1.5 + 1.5 * unit(rng)) : z * (0.25 + 0.35 * unit(rng)))
                            : z * (1 + noise(rng));
    samples.push_back({p, zi, 0, 0});
  }
  const DepthAlignment a = FitDepthSamples(samples, 20);
  ASSERT_TRUE(a.ok);
  EXPECT_NEAR(a.scale, kScale, 0.02 * kScale);
  EXPECT_NEAR(a.shift, kShift, 0.3);
  // Nearly all of the 165 inliers kept, none of the 135 outliers.
  int kept_outliers = 0, kept_inliers = 0;
  for (int i = 0; i < 300; ++i) (i % 20 < 9 ? kept_outliers : kept_inliers) += a.inlier[i];
  EXPECT_EQ(kept_outliers, 0);
  EXPECT_GE(kept_inliers, 155);
}

TEST(SfmDepth, UsesOnlyTrackedPointsAndRefusesTooFew) {
  const Frame f = PlaneFrame();
  PointCloud cloud;
  for (int i = 0; i < 30; ++i) {
    const double x = 1 + i, y = 3 + i % 20;
    cloud.xyz.push_back(PointAt(f, x, y, SurfaceDepth(f, x, y)));
    // Frame 0 observes the first 10 points only; frame 1 all of them.
    cloud.tracks.push_back(i < 10 ? std::vector<uint32_t>{0, 1} : std::vector<uint32_t>{1});
  }
  cloud.xyz.push_back({0, 0, -1});  // behind the camera
  cloud.tracks.push_back({0, 1});
  EXPECT_EQ(FitDepthPriorToPoints(f, 0, cloud, 5).points, 10);
  EXPECT_FALSE(FitDepthPriorToPoints(f, 0, cloud, 20).ok);
  const DepthAlignment a = FitDepthPriorToPoints(f, 1, cloud, 20);
  EXPECT_TRUE(a.ok);
  EXPECT_EQ(a.points, 30);
  EXPECT_NEAR(a.scale, kScale, 1e-4);
  Frame no_prior = f;
  no_prior.SetDepth(torch::Tensor());
  EXPECT_FALSE(FitDepthPriorToPoints(no_prior, 1, cloud, 3).ok);
}

// A 96 x 72 frame whose prior is off by a low-frequency factor of up to +-4 % (one cycle across the
// image), as a monocular network's is: the smooth map undoes what a global affine fit cannot, also
// with 10 % of the samples 30 % too far (another surface) and without samples in one corner.
TEST(SmoothAffine, UndoesALowFrequencyErrorThatAGlobalFitLeaves) {
  constexpr int kW = 96, kH = 72;
  auto factor = [](double x, double y) {
    return 1 + 0.04 * std::cos(2 * M_PI * x / kW + 0.4) * std::cos(M_PI * y / kH + 0.2);
  };
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uz(1.5, 4.0), u01(0, 1);
  std::vector<DepthSample> samples, truth;
  for (int y = 1; y < kH; y += 3)
    for (int x = 1; x < kW; x += 3) {
      const double z = uz(rng);
      const double prior = (z / factor(x, y) - kShift) / kScale;  // z = (s p + t) * factor
      truth.push_back({prior, z, double(x), double(y)});
      if (x > 0.8 * kW && y > 0.7 * kH) continue;  // no samples in the lower right corner
      samples.push_back({prior, u01(rng) < 0.1 ? 1.3 * z : z, double(x), double(y)});
    }
  const DepthAlignment global = FitDepthSamples(samples, 20);
  ASSERT_TRUE(global.ok);
  const SmoothAffineMap map = FitSmoothAffine(samples, kW, kH, global);
  ASSERT_FALSE(map.empty());
  EXPECT_EQ(map.nodes_x, 6);
  EXPECT_EQ(map.nodes_y, 5);
  std::vector<double> global_error, map_error;
  for (const auto& t : truth) {
    global_error.push_back(std::abs((global.scale * t.prior + global.shift) / t.z - 1));
    map_error.push_back(std::abs(map.Apply(t.x, t.y, t.prior) / t.z - 1));
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const double g = median(global_error), m = median(map_error);
  EXPECT_GT(g, 0.01);
  EXPECT_LT(m, 0.004) << "global fit " << g;
  EXPECT_LT(*std::max_element(map_error.begin(), map_error.end()), 0.03);
  // Map() is Apply() at the pixel centres, 0 where the prior is not positive.
  torch::Tensor prior = torch::full({kH, kW}, 1.0f);
  prior[3][5] = 0;
  const torch::Tensor z = map.Map(prior);
  EXPECT_EQ(z[3][5].item<float>(), 0);
  EXPECT_NEAR(z[10][20].item<float>(), map.Apply(20.5, 10.5, 1.0), 1e-5);
  // Too few samples for the grid: no map.
  EXPECT_TRUE(FitSmoothAffine(std::vector<DepthSample>(samples.begin(), samples.begin() + 50), kW, kH, global).empty());
}

TEST(SfmDepth, AnchoredLossMatchesFormulaAndGradient) {
  const auto kD = torch::TensorOptions().dtype(torch::kFloat64);
  torch::manual_seed(1);
  const torch::Tensor target = torch::rand({5, 6}, kD) + 1;
  const torch::Tensor mask = torch::rand({5, 6}, kD) > 0.3;
  const torch::Tensor depth = target + 0.3 * torch::randn({5, 6}, kD);
  double sum = 0;
  int n = 0;
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 6; ++x)
      if (mask[y][x].item<bool>()) {
        sum += std::abs(depth[y][x].item<double>() - target[y][x].item<double>()) / target[y][x].item<double>();
        ++n;
      }
  EXPECT_NEAR(AnchoredDepthLoss(depth, target, mask).item<double>(), sum / n, 1e-12);
  EXPECT_LT(GradientError([&](const torch::Tensor& d) { return AnchoredDepthLoss(d, target, mask); }, depth), 1e-6);
  EXPECT_EQ(AnchoredDepthLoss(depth, target, torch::zeros_like(mask)).item<double>(), 0.0);
}

}  // namespace
}  // namespace atlasgs
