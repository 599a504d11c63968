#include "atlasgs/train/sfm_depth.h"

#include <gtest/gtest.h>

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
  f.depth = torch::zeros({30, 40});
  auto d = f.depth.accessor<float, 2>();
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) d[y][x] = static_cast<float>(((2 + 0.02 * (x + 0.5)) - kShift) / kScale);
  return f;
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
    const double z = 2 + 0.02 * (std::floor(x) + 0.5);  // the prior is sampled at the pixel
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

TEST(SfmDepth, UsesOnlyTrackedPointsAndRefusesTooFew) {
  const Frame f = PlaneFrame();
  PointCloud cloud;
  for (int i = 0; i < 30; ++i) {
    const double x = 1 + i, y = 3 + i % 20;
    cloud.xyz.push_back(PointAt(f, x, y, 2 + 0.02 * (std::floor(x) + 0.5)));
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
  no_prior.depth = torch::Tensor();
  EXPECT_FALSE(FitDepthPriorToPoints(no_prior, 1, cloud, 3).ok);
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
