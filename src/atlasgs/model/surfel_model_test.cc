#include "atlasgs/model/surfel_model.h"

#include <gtest/gtest.h>

namespace atlasgs {
namespace {

TEST(SurfelModel, InitialisationAndDecodeFollow2dgs) {
  SurfelModel m;
  m.InitFromPoints({{0, 0, 1}, {0.1, 0, 1}, {0, 0.1, 1}, {0.1, 0.1, 1}}, {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0.5, 0.5, 0.5}});
  EXPECT_EQ(m.NumSurfels(), 4);
  const DecodedSurfels d = m.Decode(Eigen::Vector3d(0, 0, -1));
  // Degree 0: colour = C0 * RGB2SH(rgb) + 0.5 = rgb (clamped at 0).
  EXPECT_NEAR(d.colors[0][0].item<float>(), 1.f, 1e-6);
  EXPECT_NEAR(d.colors[1][0].item<float>(), 0.f, 1e-6);
  EXPECT_NEAR(d.opacities[2].item<float>(), 0.1f, 1e-6);
  EXPECT_NEAR(d.scales[0][0].item<float>(), 0.1f * std::sqrt((1 + 1 + 2) / 3.0f), 1e-5);  // 3-NN: 0.1, 0.1, 0.1414
  EXPECT_LT((d.quats.norm(2, 1) - 1).abs().max().item<float>(), 1e-6);
  EXPECT_NEAR(d.semantics[3].sum().item<float>(), 1.f, 1e-6);
}

TEST(SurfelModel, ShDegreeOneMatchesBasis) {
  torch::Tensor sh = torch::zeros({1, 16, 3});
  sh[0][3][0] = 1.0;  // coefficient of -C1 * x
  const torch::Tensor dir = torch::tensor({{-1.0f, 0.0f, 0.0f}});
  EXPECT_NEAR(EvaluateSh(1, sh, dir)[0][0].item<float>(), 0.5f + 0.4886025f, 1e-6);
  EXPECT_NEAR(EvaluateSh(0, sh, dir)[0][0].item<float>(), 0.5f, 1e-6);
}

TEST(SurfelModel, CloneSmallSplitLargePruneTransparent) {
  SurfelModel m;
  m.InitFromPoints({{0, 0, 1}, {1, 0, 1}, {2, 0, 1}, {3, 0, 1}}, std::vector<Eigen::Vector3f>(4, Eigen::Vector3f(0.5f, 0.5f, 0.5f)));
  {
    torch::NoGradGuard g;
    auto s = m.params().Param("scaling");
    s[0].fill_(std::log(0.005));  // small: clone (percent_dense 0.01 x extent 1)
    s[1].fill_(std::log(0.5));    // large: split
    s[2].fill_(std::log(0.005));
    s[3].fill_(std::log(0.005));
    m.params().Param("opacity")[3].fill_(-5.0);  // sigmoid(-5) < 0.05: pruned
  }
  m.ResetStats();
  // Surfels 0 and 1 get a high mean gradient, 2 a low one.
  const torch::Tensor radii = torch::tensor({5, 5, 5, 5}, torch::kInt32);
  const torch::Tensor g = torch::tensor({{3e-4, 0.0}, {0.0, 4e-4}, {1e-5, 0.0}, {0.0, 0.0}});
  m.AccumulateStats(radii, g);
  const auto counts = m.DensifyAndPrune(/*extent=*/1.0, /*prune_big=*/false);
  EXPECT_EQ(counts[0], 1);  // cloned
  EXPECT_EQ(counts[1], 1);  // split into 2, parent removed
  EXPECT_EQ(counts[2], 1);  // transparent surfel 3
  // 4 + 1 clone + 2 children - parent - transparent = 5.
  ASSERT_EQ(m.NumSurfels(), 5);
  const torch::Tensor s = torch::exp(m.params().Param("scaling"));
  // The two children carry scale 0.5 / 1.6.
  EXPECT_EQ(((s.select(1, 0) - 0.5 / 1.6).abs() < 1e-6).sum().item<int64_t>(), 2);
  // Children lie in the parent's tangent plane around x = 1.
  const torch::Tensor xyz = m.params().Param("xyz");
  EXPECT_EQ(((xyz.select(1, 0) - 0.0).abs() < 1e-7).sum().item<int64_t>(), 2);  // original 0 + its clone
}

TEST(SurfelModel, OpacityResetCapsAtOnePercent) {
  SurfelModel m;
  m.InitFromPoints({{0, 0, 1}, {1, 0, 1}}, std::vector<Eigen::Vector3f>(2, Eigen::Vector3f(0.5f, 0.5f, 0.5f)));
  {
    torch::NoGradGuard g;
    m.params().Param("opacity")[0].fill_(3.0);
    m.params().Param("opacity")[1].fill_(-6.0);
  }
  m.ResetOpacity();
  const torch::Tensor o = torch::sigmoid(m.params().Param("opacity"));
  EXPECT_NEAR(o[0].item<float>(), 0.01f, 1e-6);
  EXPECT_NEAR(o[1].item<float>(), 1.f / (1 + std::exp(6.f)), 1e-7);
}

}  // namespace
}  // namespace atlasgs
