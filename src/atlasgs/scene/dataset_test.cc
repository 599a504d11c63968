#include "atlasgs/scene/dataset.h"

#include <gtest/gtest.h>

#include <cmath>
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
  // 3 (image) + 2 (depth) + 4 (normal) + 4 + 1 (semantics) + 3 x 1 (far, mask, sky) bytes per pixel.
  EXPECT_EQ(f.frame.MapBytes(), int64_t(FullFrame::kW) * FullFrame::kH * 17);
  EXPECT_LT(f.frame.MapBytes(), 5.3e6);  // the float32 maps took 18.4 MB
}

TEST(Frame, MapsRoundTripWithinTheirQuantisation) {
  const FullFrame f;
  EXPECT_TRUE(f.frame.Image().equal(f.image));  // an 8-bit image is exact
  // Half precision: relative error at most 2^-11 (round to nearest of an 11-bit significand).
  EXPECT_LE(((f.frame.Depth() - f.depth).abs() / f.depth.clamp_min(1e-3)).max().item<float>(), std::ldexp(1.f, -11));
  // Octahedral 2 x 16 bit: unit vectors within 1e-4 rad of the input, on both hemispheres.
  const torch::Tensor n = f.frame.Normal();
  EXPECT_LE((n.norm(2, -1) - 1).abs().max().item<float>(), 1e-6f);
  const torch::Tensor a = n.to(torch::kFloat64), b = f.normal.to(torch::kFloat64);
  const torch::Tensor angle = torch::atan2(torch::cross(a, b, -1).norm(2, -1), (a * b).sum(-1));
  EXPECT_LE(angle.max().item<double>(), 1e-4);
  EXPECT_GT((f.normal.select(2, 2) < 0).sum().item<int64_t>(), 100000);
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

// The one-pixel getters (used where decoding whole maps of every frame would hold them all at
// once) give exactly the whole-map getters' values.
TEST(Frame, PixelGettersGiveTheMapsValuesBitForBit) {
  const FullFrame f;
  const torch::Tensor depth = f.frame.Depth().contiguous(), prob = f.frame.SemanticProb().contiguous();
  const float* d = depth.data_ptr<float>();
  const float* p = prob.data_ptr<float>();
  int64_t depth_mismatches = 0, prob_mismatches = 0;
  for (int y = 0; y < FullFrame::kH; ++y)
    for (int x = 0; x < FullFrame::kW; ++x, ++d, p += kNumSemanticClasses) {
      depth_mismatches += f.frame.DepthAt(x, y) != *d;
      const Eigen::Vector4f q = f.frame.SemanticProbAt(x, y);
      for (int c = 0; c < kNumSemanticClasses; ++c) prob_mismatches += q[c] != p[c];
    }
  EXPECT_EQ(depth_mismatches, 0);
  EXPECT_EQ(prob_mismatches, 0);
  EXPECT_THROW(f.frame.DepthAt(0, FullFrame::kH), std::exception);
  EXPECT_THROW(f.frame.SemanticProbAt(-1, 0), std::exception);
  EXPECT_THROW(Frame{}.DepthAt(0, 0), std::exception);
}

TEST(Frame, OutOfRangeAndNonFiniteValuesAreClampedAndUndefinedClears) {
  Frame f;
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  f.SetImage(torch::tensor({-0.5f, 1.5f, nan}).reshape({1, 1, 3}));
  EXPECT_TRUE(f.Image().equal(torch::tensor({0.f, 1.f, 0.f}).reshape({1, 1, 3})));
  f.SetSemantics(torch::tensor({inf, -inf, nan, 0.5f}).reshape({1, 1, 4}), torch::tensor({2.f}).reshape({1, 1}));
  EXPECT_TRUE(f.SemanticProb().equal(torch::tensor({1.f, 0.f, 0.f, 128 / 255.0f}).reshape({1, 1, 4})));
  EXPECT_TRUE(f.SemanticConf().equal(torch::ones({1, 1})));
  // Zero and non-finite normals come back as zero, a vector of any length as its direction: the axes
  // exactly, a direction on a fold of the octahedron within the quantisation.
  f.SetNormal(torch::tensor({0.f, 0.f, 0.f, nan, 0.f, 1.f, 0.f, 0.f, -2.f, 0.f, -1.f, 0.f, 1.f, 0.f, -1.f})
                  .reshape({1, 5, 3}));
  EXPECT_TRUE(f.HasImage() && f.HasNormal());
  const float r = std::sqrt(0.5f);
  EXPECT_TRUE(torch::allclose(f.Normal(), torch::tensor({0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, -1.f, 0.f, -1.f, 0.f,
                                                         r, 0.f, -r}).reshape({1, 5, 3}), 0, 1e-4));
  EXPECT_TRUE(f.Normal().slice(1, 0, 4).equal(torch::tensor({0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, -1.f, 0.f, -1.f, 0.f})
                                                   .reshape({1, 4, 3})));
  // Depth beyond the half range is clamped to it; NaN and inf stay (the readers make them invalid).
  f.SetDepth(torch::tensor({1e6f, -1e6f, 2.5f, inf, nan}).reshape({1, 5}));
  const torch::Tensor depth = f.Depth();
  EXPECT_TRUE(depth.slice(1, 0, 3).equal(torch::tensor({65504.f, -65504.f, 2.5f}).reshape({1, 3})));
  EXPECT_TRUE(std::isinf(depth[0][3].item<float>()) && std::isnan(depth[0][4].item<float>()));
  f.SetImage(torch::Tensor());
  f.SetNormal(torch::Tensor());
  EXPECT_FALSE(f.HasImage() || f.HasNormal());
  EXPECT_FALSE(f.Image().defined());
  EXPECT_THROW(f.SetSemantics(torch::zeros({1, 1, 4}), torch::Tensor()), std::exception);
  EXPECT_THROW(f.SetImage(torch::zeros({1, 1, 3}, torch::kUInt8)), std::exception);  // floats only
}

}  // namespace
}  // namespace atlasgs
