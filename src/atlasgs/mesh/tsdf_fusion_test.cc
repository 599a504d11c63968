#include "atlasgs/mesh/tsdf_fusion.h"

#include <gtest/gtest.h>

#include <cmath>

namespace atlasgs {
namespace {

TEST(TsdfFusion, Open3DIntrinsicsUseIntegerPixelCentres) {
  const Open3DPinhole p = ToOpen3DPinhole({640, 480, 500, 510, 320, 240});
  EXPECT_DOUBLE_EQ(p.cx, 319.5);  // the reference's (W - 1) / 2
  EXPECT_DOUBLE_EQ(p.cy, 239.5);
  EXPECT_DOUBLE_EQ(p.fx, 500);
  EXPECT_DOUBLE_EQ(p.fy, 510);
}

TEST(TsdfFusion, OptionsValidate) {
  TsdfOptions o;
  EXPECT_NO_THROW(o.Validate());
  EXPECT_DOUBLE_EQ(o.Truncation(), 0.05);
  o.sdf_trunc = 0.03;
  EXPECT_DOUBLE_EQ(o.Truncation(), 0.03);
  o.voxel_size = 0;
  EXPECT_THROW(o.Validate(), std::exception);
  o = {};
  o.depth_cut = -1;
  EXPECT_THROW(o.Validate(), std::exception);
}

// A fronto-parallel wall at z = 2 seen by one off-centre camera: the fused surface lies at z = 2 and
// covers the image's footprint on the wall (tests the principal-point convention at the borders).
TEST(TsdfFusion, FusesAFlatWall) {
  Camera cam;
  cam.intrinsics = {60, 40, 50, 50, 20, 15};  // off-centre principal point
  TsdfOptions o;
  o.voxel_size = 0.01;
  o.use_color = true;
  TsdfFusion fusion(o);
  std::vector<float> depth(60 * 40, 2.0f), rgb(60 * 40 * 3, 0.25f);
  fusion.Integrate(cam, depth.data(), rgb.data());
  const TriangleMesh m = fusion.Extract();
  ASSERT_GT(m.vertices.size(), 1000u);
  ASSERT_EQ(m.vertex_colors.size(), m.vertices.size());
  double min_x = 1e9, max_x = -1e9;
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    EXPECT_NEAR(m.vertices[i].z(), 2.0, 0.01);
    EXPECT_NEAR(m.vertex_colors[i].x(), 64.0 / 255, 0.01);
    min_x = std::min(min_x, m.vertices[i].x()), max_x = std::max(max_x, m.vertices[i].x());
  }
  // Image x in [0, 60] maps to world x = (u - 20) / 50 * 2 in [-0.8, 1.6].
  EXPECT_NEAR(min_x, -0.8, 0.05);
  EXPECT_NEAR(max_x, 1.6, 0.05);
  // Depths beyond the cut are ignored.
  TsdfOptions near = o;
  near.depth_cut = 1.5;
  TsdfFusion none(near);
  none.Integrate(cam, depth.data());
  EXPECT_TRUE(none.Extract().triangles.empty());
}

}  // namespace
}  // namespace atlasgs
