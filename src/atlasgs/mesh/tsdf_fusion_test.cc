#include "atlasgs/mesh/tsdf_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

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

// Mean signed distance of the fused surface to the plane z = 2 + 0.5 x, when the exact depth of that
// plane (as seen by `truth`) is integrated as if taken by `assumed`.
double PlaneBias(const Camera& truth, const Camera& assumed) {
  const Intrinsics& k = truth.intrinsics;
  std::vector<float> depth(size_t(k.width) * k.height);
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) {
      const double a = (x + 0.5 - k.cx) / k.fx;  // ray through the pixel centre: X = a Z
      depth[size_t(y) * k.width + x] = float(2.0 / (1.0 - 0.5 * a));
    }
  TsdfOptions o;
  o.use_color = false;
  TsdfFusion fusion(o);
  fusion.Integrate(assumed, depth.data());
  const TriangleMesh m = fusion.Extract();
  EXPECT_GT(m.vertices.size(), 1000u);
  double sum = 0;
  for (const auto& v : m.vertices) sum += (v.z() - 2.0 - 0.5 * v.x()) / std::sqrt(1.25);
  return sum / m.vertices.size();
}

// The half-pixel convention matters on a slanted surface: with the right conversion the fused plane is
// unbiased; treating pixel centres as integers (passing cx unchanged to Open3D, i.e. a camera whose cx
// is 0.5 px larger) shifts it by half a pixel's footprint, ~4 mm here.
TEST(TsdfFusion, SlantedPlaneIsUnbiasedWithTheRightPixelConvention) {
  Camera cam;
  cam.intrinsics = {60, 40, 120, 120, 30, 20};
  Camera wrong = cam;
  wrong.intrinsics.cx += 0.5;
  const double right_bias = PlaneBias(cam, cam), wrong_bias = PlaneBias(cam, wrong);
  std::printf("slanted plane bias: right %.5f m, half-pixel off %.5f m\n", right_bias, wrong_bias);
  EXPECT_LT(std::abs(right_bias), 0.001) << right_bias;
  EXPECT_GT(std::abs(wrong_bias), 0.0025) << wrong_bias;
}

}  // namespace
}  // namespace atlasgs
