#include "atlasgs/scene/dataset.h"

#include <gtest/gtest.h>

#include <limits>

namespace atlasgs {
namespace {

// A 640x480 frame with every map set from float maps of known content.
struct FullFrame {
  static constexpr int kW = 640, kH = 480;
  torch::Tensor image, depth, normal, prob, conf, flag;
  Frame frame;
  FullFrame() {
    torch::manual_seed(3);
    image = torch::randint(0, 256, {kH, kW, 3}).to(torch::kFloat32) / 255.0f;  // as an 8-bit file decodes
    depth = torch::rand({kH, kW}) * 20;
    normal = torch::nn::functional::normalize(torch::randn({kH, kW, 3}), torch::nn::functional::NormalizeFuncOptions().dim(2));
    prob = torch::softmax(torch::randn({kH, kW, kNumSemanticClasses}), 2);
    conf = torch::rand({kH, kW});
    flag = (torch::rand({kH, kW}) > 0.5).to(torch::kFloat32);
    frame.SetImage(image);
    frame.SetDepth(depth);
    frame.SetDepthFar(flag);
    frame.SetNormal(normal);
    frame.SetSemantics(prob, conf);
    frame.SetMask(flag);
    frame.SetSky(1 - flag);
  }
};

TEST(Frame, MapsAreHeldCompactly) {
  const FullFrame f;
  // 3 (image) + 4 (depth) + 12 (normal) + 4 + 1 (semantics) + 3 x 1 (far, mask, sky) bytes per pixel.
  EXPECT_EQ(f.frame.MapBytes(), int64_t(FullFrame::kW) * FullFrame::kH * 27);
  EXPECT_LT(f.frame.MapBytes(), 8.5e6);  // the float32 maps took 18.4 MB
}

TEST(Frame, MapsRoundTripWithinTheirQuantisation) {
  const FullFrame f;
  EXPECT_TRUE(f.frame.Image().equal(f.image));  // an 8-bit image is exact
  EXPECT_TRUE(f.frame.Depth().equal(f.depth));
  EXPECT_TRUE(f.frame.Normal().equal(f.normal));
  EXPECT_LE((f.frame.SemanticProb() - f.prob).abs().max().item<float>(), 0.5f / 255 + 1e-7f);
  EXPECT_LE((f.frame.SemanticConf() - f.conf).abs().max().item<float>(), 0.5f / 255 + 1e-7f);
  EXPECT_TRUE(f.frame.DepthFar().equal(f.flag));
  EXPECT_TRUE(f.frame.Mask().equal(f.flag));
  EXPECT_TRUE(f.frame.Sky().equal(1 - f.flag));
  for (int k : {0, 17, 639 * 480 + 5}) {
    const int x = k % FullFrame::kW, y = k / FullFrame::kW % FullFrame::kH;
    for (int c = 0; c < 3; ++c) EXPECT_EQ(f.frame.RgbAt(x, y)[c], f.image[y][x][c].item<float>());
  }
  EXPECT_THROW(f.frame.RgbAt(FullFrame::kW, 0), std::exception);
}

TEST(Frame, OutOfRangeAndNonFiniteValuesAreClampedAndUndefinedClears) {
  Frame f;
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  f.SetImage(torch::tensor({-0.5f, 1.5f, nan}).reshape({1, 1, 3}));
  EXPECT_TRUE(f.Image().equal(torch::tensor({0.f, 1.f, 0.f}).reshape({1, 1, 3})));
  f.SetSemantics(torch::tensor({inf, -inf, nan, 0.5f}).reshape({1, 1, 4}), torch::tensor({2.f}).reshape({1, 1}));
  EXPECT_TRUE(f.SemanticProb().equal(torch::tensor({1.f, 0.f, 0.f, 128 / 255.0f}).reshape({1, 1, 4})));
  EXPECT_TRUE(f.SemanticConf().equal(torch::ones({1, 1})));
  f.SetNormal(torch::zeros({1, 1, 3}));
  EXPECT_TRUE(f.HasImage() && f.HasNormal());
  f.SetImage(torch::Tensor());
  f.SetNormal(torch::Tensor());
  EXPECT_FALSE(f.HasImage() || f.HasNormal());
  EXPECT_FALSE(f.Image().defined());
  EXPECT_THROW(f.SetSemantics(torch::zeros({1, 1, 4}), torch::Tensor()), std::exception);
  EXPECT_THROW(f.SetImage(torch::zeros({1, 1, 3}, torch::kUInt8)), std::exception);  // floats only
}

}  // namespace
}  // namespace atlasgs
