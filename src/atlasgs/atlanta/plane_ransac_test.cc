#include "atlasgs/atlanta/plane_ransac.h"

#include <gtest/gtest.h>

#include <random>

namespace atlasgs {
namespace {

TEST(PlaneRansac, RecoversPlaneWithFortyPercentOutliers) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.003);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  const Eigen::Vector3d n_true = Eigen::Vector3d(0.2, -0.3, 0.93).normalized();
  const double d_true = 1.7;  // n . x = d
  const Eigen::Vector3d a = n_true.unitOrthogonal(), b = n_true.cross(a);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 1200; ++i) pts.push_back(d_true * n_true + u(rng) * a + u(rng) * b + noise(rng) * n_true);
  for (int i = 0; i < 800; ++i) pts.emplace_back(u(rng), u(rng), u(rng));  // 40% outliers
  const PlaneFit fit = FitPlaneRansac(pts);
  ASSERT_TRUE(fit.ok);
  const double cosang = std::abs(fit.normal.dot(n_true));
  EXPECT_GT(cosang, std::cos(0.5 * M_PI / 180));
  const double d = fit.normal.dot(n_true) > 0 ? -fit.offset : fit.offset;
  EXPECT_NEAR(d, d_true, 0.01);
  EXPECT_GE(fit.inliers, 1200);
  // Deterministic for a seed.
  const PlaneFit again = FitPlaneRansac(pts);
  EXPECT_EQ(again.normal, fit.normal);
  EXPECT_EQ(again.offset, fit.offset);
}

TEST(PlaneRansac, TooFewPointsIsNotOk) {
  EXPECT_FALSE(FitPlaneRansac({{0, 0, 0}, {1, 0, 0}}).ok);
  EXPECT_FALSE(FitPlaneRansac({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}}).ok);  // collinear only
}

}  // namespace
}  // namespace atlasgs
