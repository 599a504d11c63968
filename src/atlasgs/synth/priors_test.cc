#include "atlasgs/synth/priors.h"

#include <gtest/gtest.h>

#include <cmath>

#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/raycaster.h"
#include "atlasgs/synth/render.h"
#include "atlasgs/synth/trajectory.h"

namespace atlasgs {
namespace {

struct Fixture {
  SynthOptions options;
  std::vector<Camera> cameras;
  std::vector<ViewRender> views;
};

const Fixture& Views(SynthSceneType type) {
  static Fixture room, street;
  Fixture& f = type == SynthSceneType::kRoom ? room : street;
  if (f.views.empty()) {
    f.options.scene = type;
    f.options.num_views = 3;
    f.options.width = 96;
    f.options.height = 72;
    const SynthScene scene = BuildScene(type, 2);
    const RayCaster caster(scene.vertices, scene.triangles);
    f.cameras = SynthTrajectory(scene, f.options);
    for (const auto& c : f.cameras) f.views.push_back(RenderView(scene, caster, c, 1, 3));
  }
  return f;
}

TEST(SynthPriors, NoneEqualsGroundTruth) {
  const Fixture& f = Views(SynthSceneType::kStreet);
  for (size_t v = 0; v < f.views.size(); ++v) {
    const ViewRender& gt = f.views[v];
    const PriorMaps p = SimulatePriors(gt, f.cameras[v].intrinsics, PriorNoiseModel::ForLevel(PriorNoiseLevel::kNone), 9);
    EXPECT_EQ(p.depth, gt.depth);
    for (size_t i = 0; i < gt.depth.size(); ++i) {
      if (gt.depth[i] > 0) {
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(p.normal[3 * i + c], gt.normal[3 * i + c], 1e-6);
        ASSERT_EQ(p.confidence[i], 1.f);
        ASSERT_EQ(p.probabilities[4 * i + gt.label[i]], 1.f);
      } else {
        ASSERT_NEAR(p.confidence[i], 0.1f, 1e-7);  // sky: "other" with the void confidence
        ASSERT_EQ(p.probabilities[4 * i + kLabelOther], 1.f);
      }
    }
  }
}

TEST(SynthPriors, DefaultNoiseHasTheDocumentedAmplitudes) {
  const Fixture& f = Views(SynthSceneType::kRoom);
  const PriorNoiseModel model = PriorNoiseModel::ForLevel(PriorNoiseLevel::kDefault);
  for (size_t v = 0; v < f.views.size(); ++v) {
    const ViewRender& gt = f.views[v];
    const PriorMaps p = SimulatePriors(gt, f.cameras[v].intrinsics, model, 100 + v);
    EXPECT_GE(p.depth_scale, 0.8);
    EXPECT_LE(p.depth_scale, 1.2);
    EXPECT_LE(std::abs(p.depth_shift), 0.2);
    double angle_sum = 0, wrong = 0, n = 0, conf_boundary = 0, conf_far = 0, nb = 0, nf = 0;
    for (size_t i = 0; i < gt.depth.size(); ++i) {
      ASSERT_GT(gt.depth[i], 0);
      // Depth: affine-mapped GT within the +-5 % distortion and a few sigma of 1 % noise.
      const double affine = p.depth_scale * gt.depth[i] + p.depth_shift;
      EXPECT_NEAR(p.depth[i] / affine, 1.0, 0.05 + 0.05);
      const Eigen::Vector3d a(p.normal[3 * i], p.normal[3 * i + 1], p.normal[3 * i + 2]);
      const Eigen::Vector3d b(gt.normal[3 * i], gt.normal[3 * i + 1], gt.normal[3 * i + 2]);
      ASSERT_NEAR(a.norm(), 1.0, 1e-5);
      angle_sum += std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / M_PI;
      wrong += p.label[i] != gt.label[i];
      n += 1;
      // Confidence: lower right at GT boundaries than well inside regions.
      const int x = i % gt.width, y = i / gt.width;
      bool boundary = false, far = x > 6 && y > 6 && x < gt.width - 7 && y < gt.height - 7;
      for (int dy = -6; dy <= 6 && far; ++dy)
        for (int dx = -6; dx <= 6; ++dx) far &= gt.label[(y + dy) * gt.width + x + dx] == gt.label[i];
      if (x > 0 && gt.label[i - 1] != gt.label[i]) boundary = true;
      if (boundary) conf_boundary += p.confidence[i], nb += 1;
      if (far && p.label[i] == gt.label[i]) conf_far += p.confidence[i], nf += 1;
      float sum = 0;
      for (int c = 0; c < 4; ++c) sum += p.probabilities[4 * i + c];
      ASSERT_NEAR(sum, 1.f, 1e-5);
    }
    const double mean_angle = angle_sum / n;
    EXPECT_GT(mean_angle, 2.5);   // ~5 deg noise plus blur at creases
    EXPECT_LT(mean_angle, 12.0);
    EXPECT_GT(wrong / n, 0.03);   // ~5 % blobs plus boundary errors
    EXPECT_LT(wrong / n, 0.2);
    ASSERT_GT(nb, 0);
    ASSERT_GT(nf, 0);
    EXPECT_LT(conf_boundary / nb, conf_far / nf - 0.2);
  }
}

// Mean normal error (deg) and mislabelled fraction of a prior against GT.
std::pair<double, double> PriorErrors(const ViewRender& gt, const PriorMaps& p) {
  double angle = 0, wrong = 0;
  for (size_t i = 0; i < gt.depth.size(); ++i) {
    const Eigen::Vector3d a(p.normal[3 * i], p.normal[3 * i + 1], p.normal[3 * i + 2]);
    const Eigen::Vector3d b(gt.normal[3 * i], gt.normal[3 * i + 1], gt.normal[3 * i + 2]);
    angle += std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / M_PI;
    wrong += p.label[i] != gt.label[i];
  }
  return {angle / gt.depth.size(), wrong / gt.depth.size()};
}

TEST(SynthPriors, StrongNoiseIsLargerThanDefault) {
  const Fixture& f = Views(SynthSceneType::kRoom);
  for (size_t v = 0; v < f.views.size(); ++v) {
    const auto& k = f.cameras[v].intrinsics;
    const auto d = PriorErrors(f.views[v], SimulatePriors(f.views[v], k, PriorNoiseModel::ForLevel(PriorNoiseLevel::kDefault), v));
    const auto s = PriorErrors(f.views[v], SimulatePriors(f.views[v], k, PriorNoiseModel::ForLevel(PriorNoiseLevel::kStrong), v));
    EXPECT_GT(s.first, 1.5 * d.first);
    EXPECT_GT(s.second, 1.3 * d.second);
  }
}

TEST(SynthPriors, NormalPngUsesTheReferenceDecoding) {
  std::vector<float> n = {0.f, 0.f, -1.f, 0.6f, -0.8f, 0.f};
  const ImageU8 img = EncodeNormalPng(n, 2, 1);
  for (size_t i = 0; i < n.size(); ++i) {
    const double decoded = -(2.0 * img.pixels[i] / 255.0 - 1.0);  // reference: n = -(2 rgb - 1)
    EXPECT_NEAR(decoded, n[i], 1.0 / 255 + 1e-9);
  }
  EXPECT_EQ(img.pixels[2], 255);  // camera-facing => blue > 0.5
}

}  // namespace
}  // namespace atlasgs
