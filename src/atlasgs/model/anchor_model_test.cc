#include "atlasgs/model/anchor_model.h"

#include <gtest/gtest.h>

namespace atlasgs {
namespace {

std::vector<Eigen::Vector3d> GridPoints() {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 5; ++j) {
      pts.emplace_back(0.1 * i, 0.1 * j, 2.0);
      pts.emplace_back(0.1 * i + 0.001, 0.1 * j - 0.002, 2.0);  // same voxel as the previous point
    }
  return pts;
}

TEST(AnchorModel, VoxelizationDeduplicatesAndSnaps) {
  const torch::Tensor v = VoxelizePoints(GridPoints(), 0.01);
  EXPECT_EQ(v.size(0), 30);
  EXPECT_NEAR(v[7][0].item<float>(), 0.1f, 1e-6);
}

TEST(AnchorModel, InitialisationFollowsTheReference) {
  AnchorModel model;
  model.InitFromPoints(GridPoints());
  EXPECT_EQ(model.NumAnchors(), 30);
  // Grid spacing 0.1: the 3 nearest anchors of an interior anchor are at 0.1 -> log(0.1).
  const torch::Tensor s = model.params().Param("scaling");
  EXPECT_NEAR(s[7][0].item<float>(), std::log(0.1), 1e-4);
  EXPECT_EQ(s.size(1), 5);
  EXPECT_EQ(model.params().Param("offset").sizes(), (std::vector<int64_t>{30, 10, 3}));
  EXPECT_EQ(model.params().Param("anchor_feat").abs().sum().item<float>(), 0.f);
}

TEST(AnchorModel, DecodeShapesAndActivations) {
  AnchorModel model;
  model.InitFromPoints(GridPoints());
  const DecodedSurfels d = model.DecodeAll(Eigen::Vector3d(0, 0, 0));
  ASSERT_EQ(d.size(), 300);  // tanh(0.1) > 0: all K=10 surfels of the 30 anchors exist
  EXPECT_NEAR(d.opacities.mean().item<float>(), std::tanh(0.1), 1e-3);
  EXPECT_LT((d.means - model.anchors().repeat_interleave(10, 0)).abs().max().item<float>(), 1e-7);
  const torch::Tensor max_scale = torch::exp(model.params().Param("scaling").slice(1, 3, 5)).repeat_interleave(10, 0);
  EXPECT_TRUE((d.scales > 1e-4).all().item<bool>());
  EXPECT_TRUE((d.scales <= max_scale + 1e-4 + 1e-7).all().item<bool>());
  EXPECT_LT((d.quats.norm(2, 1) - 1).abs().max().item<float>(), 1e-5);
  EXPECT_TRUE(((d.colors > 0) & (d.colors < 1)).all().item<bool>());
  EXPECT_LT((d.semantics.sum(1) - 1).abs().max().item<float>(), 1e-5);
  EXPECT_TRUE(d.slot_ids.equal(torch::arange(300)));
  // Gradients reach the features and the MLPs.
  (d.colors.sum() + d.opacities.sum() + d.scales.sum()).backward();
  EXPECT_GT(model.params().Param("mlp_color.w2").grad().abs().sum().item<float>(), 0.f);
  EXPECT_GT(model.params().Param("anchor_feat").grad().abs().sum().item<float>(), 0.f);
}

TEST(AnchorModel, NegativeOpacitySurfelsDoNotExist) {
  AnchorModel model;
  model.InitFromPoints(GridPoints());
  torch::NoGradGuard g;
  auto b2 = model.params().Param("mlp_opacity.b2");
  b2.copy_(torch::tensor({0.1, -0.1, 0.1, -0.1, 0.1, 0.1, 0.1, 0.1, 0.1, -0.2}));
  const DecodedSurfels d = model.DecodeAll(Eigen::Vector3d::Zero());
  EXPECT_EQ(d.size(), 30 * 7);
  EXPECT_TRUE((d.opacities > 0).all().item<bool>());
  EXPECT_EQ((torch::remainder(d.slot_ids, 10) == 1).sum().item<int64_t>(), 0);
}

TEST(AnchorModel, FrustumCullingIsConservativeAndCulls) {
  AnchorModel model;
  std::vector<Eigen::Vector3d> pts = {{0, 0, 3}, {0, 0, -3}, {30, 0, 3}, {1.4, 0, 3}, {0, 0, 0.1}};
  model.InitFromPoints(pts);
  Camera cam{{64, 48, 50, 50, 32, 24}, Rigid3()};  // at the origin looking down +z
  auto visible = [&] {
    torch::Tensor vis = model.VisibleAnchors(cam);
    return std::vector<int64_t>(vis.data_ptr<int64_t>(), vis.data_ptr<int64_t>() + vis.size(0));
  };
  auto set_log_scale = [&](int64_t anchor, double s) {
    torch::NoGradGuard g;
    model.params().Param("scaling")[anchor].fill_(s);
  };
  for (int64_t a = 0; a < 5; ++a) set_log_scale(a, std::log(0.01));  // reach = 3 x 0.01 m
  // Anchor order follows the voxel de-duplication order = input order. Half-width of the view at
  // z = 3 is 3 * 32 / 50 = 1.92, so anchor 3 (x = 1.4) is inside; 1 is behind, 2 far outside,
  // 4 before the near plane (0.1 < 0.2 - 0.03).
  EXPECT_EQ(visible(), (std::vector<int64_t>{0, 3}));
  // A surfel of anchor 4 may reach past the near plane once its scale is 0.1 m: kept.
  set_log_scale(4, std::log(0.1));
  EXPECT_EQ(visible(), (std::vector<int64_t>{0, 3, 4}));
  // An anchor just outside the side plane is kept when its offsets reach into the view.
  set_log_scale(2, std::log(0.01));
  {
    torch::NoGradGuard g;
    model.anchors();  // positions are frozen; move the reach instead
    model.params().Param("offset")[2][0] = torch::tensor({-3000.0, 0.0, 0.0});  // 30 m back towards the view
  }
  EXPECT_EQ(visible(), (std::vector<int64_t>{0, 2, 3, 4}));
}

}  // namespace
}  // namespace atlasgs
