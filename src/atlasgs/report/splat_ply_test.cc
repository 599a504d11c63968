#include "atlasgs/report/splat_ply.h"

#include <gtest/gtest.h>

#include <cmath>

#include "atlasgs/model/anchor_model.h"
#include "atlasgs/model/surfel_model.h"
#include "atlasgs/report/test_util.h"
#include "atlasgs/train/checkpoint_store.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;
using report_testing::ReadFloatPly;

SplatCloud HandMade(int degree) {
  SplatCloud s;
  s.sh_degree = degree;
  for (int i = 0; i < 3; ++i) {
    s.positions.emplace_back(i, 2 * i, -i);
    s.normals.emplace_back(0, 0, 1);
    s.sh_dc.emplace_back(0.1f * i, -0.2f, 0.3f);
    s.opacity_logit.push_back(float(i) - 1);
    s.log_scales.emplace_back(-3, -4, FlatThirdLogScale(-3, -4));
    s.rotations.emplace_back(2, 0, 0, 0);  // written normalised
    for (int j = 0; j < 3 * s.RestPerChannel(); ++j) s.sh_rest.push_back(0.01f * (100 * i + j));
  }
  return s;
}

TEST(SplatPly, HeaderAndValuesRoundTrip) {
  const fs::path dir = MakeTestDir();
  WriteSplatPly(dir / "a.ply", HandMade(1));
  const auto ply = ReadFloatPly(dir / "a.ply");
  ASSERT_EQ(ply.count, 3u);
  std::vector<std::string> expected = {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"};
  for (int i = 0; i < 9; ++i) expected.push_back("f_rest_" + std::to_string(i));
  for (const char* n : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) expected.push_back(n);
  EXPECT_EQ(ply.names, expected);
  EXPECT_FLOAT_EQ(ply.At(2, "y"), 4);
  EXPECT_FLOAT_EQ(ply.At(2, "z"), -2);
  EXPECT_FLOAT_EQ(ply.At(1, "f_dc_0"), 0.1f);
  EXPECT_FLOAT_EQ(ply.At(2, "opacity"), 1);
  EXPECT_FLOAT_EQ(ply.At(0, "scale_1"), -4);
  EXPECT_FLOAT_EQ(ply.At(0, "scale_2"), std::log(1e-4f) - 3);
  EXPECT_FLOAT_EQ(ply.At(0, "rot_0"), 1);
  EXPECT_FLOAT_EQ(ply.At(1, "f_rest_8"), 0.01f * 108);
  // Degree 0: no f_rest at all.
  WriteSplatPly(dir / "b.ply", HandMade(0));
  const auto b = ReadFloatPly(dir / "b.ply");
  EXPECT_EQ(b.names.size(), 17u);
  EXPECT_EQ(b.names[9], "opacity");
}

TEST(SplatPly, ThirdScaleIsTinyButBounded) {
  EXPECT_FLOAT_EQ(FlatThirdLogScale(std::log(0.02f), std::log(0.01f)), std::log(0.02f * 1e-4f));
  EXPECT_FLOAT_EQ(FlatThirdLogScale(-30, -40), std::log(1e-7f));
}

// A short anchor run: every anchor's surfels with positive opacity, with valid activations.
TEST(SplatPly, AnchorRunExportsEverySurfelWithPositiveOpacity) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = report_testing::TinyRoom(dir / "scene");
  report_testing::ShortRun(scene, dir / "run", "atlasgs", 20);
  const SplatCloud s = SplatsFromRun(dir / "run");
  // Expected count from the checkpoint: tanh opacities > 0 over all anchors x offsets.
  const TrainRunOptions cfg = LoadRunConfig(dir / "run");
  AnchorModel model(cfg.train.anchor);
  torch::serialize::InputArchive a;
  a.load_from(LatestCheckpoint(dir / "run").string());
  model.Load(a);
  const int64_t expected = (model.RawOpacities() > 0).sum().item<int64_t>();
  ASSERT_GT(expected, 0);
  EXPECT_EQ(int64_t(s.size()), expected);
  EXPECT_EQ(s.sh_degree, 0);
  WriteSplatPly(dir / "splats.ply", s);
  const auto ply = ReadFloatPly(dir / "splats.ply");
  ASSERT_EQ(ply.count, s.size());
  const TriangleMesh gt = ReadMeshPly(scene / "gt/mesh.ply");
  Eigen::Vector3d lo = gt.vertices[0], hi = lo;
  for (const auto& v : gt.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  size_t inside = 0;
  for (size_t i = 0; i < ply.count; ++i) {
    for (int c = 0; c < 3; ++c) {
      const float rgb = 0.5f + float(kShC0) * ply.At(i, "f_dc_" + std::to_string(c));
      ASSERT_GE(rgb, -1e-5f);
      ASSERT_LE(rgb, 1 + 1e-5f);
    }
    ASSERT_TRUE(std::isfinite(ply.At(i, "opacity")));
    const float q = std::hypot(std::hypot(ply.At(i, "rot_0"), ply.At(i, "rot_1")),
                               std::hypot(ply.At(i, "rot_2"), ply.At(i, "rot_3")));
    ASSERT_NEAR(q, 1, 1e-5);
    const float n = std::hypot(ply.At(i, "nx"), std::hypot(ply.At(i, "ny"), ply.At(i, "nz")));
    ASSERT_NEAR(n, 1, 1e-4);
    ASSERT_LT(ply.At(i, "scale_2"), std::min(ply.At(i, "scale_0"), ply.At(i, "scale_1")));
    const Eigen::Vector3d p(ply.At(i, "x"), ply.At(i, "y"), ply.At(i, "z"));
    inside += (p.array() > lo.array() - 0.3).all() && (p.array() < hi.array() + 0.3).all();
  }
  EXPECT_GT(double(inside) / ply.count, 0.95);
  // The colour depends on the viewpoint; the geometry does not.
  SplatExportOptions o;
  o.viewpoint = Eigen::Vector3d(100, 0, 0);
  o.anchors_per_chunk = 7;  // chunked decoding gives the same surfels
  const SplatCloud far = SplatsFromRun(dir / "run", o);
  ASSERT_EQ(far.size(), s.size());
  double dpos = 0, dcol = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    dpos = std::max(dpos, double((far.positions[i] - s.positions[i]).norm()));
    dcol = std::max(dcol, double((far.sh_dc[i] - s.sh_dc[i]).norm()));
  }
  EXPECT_LT(dpos, 1e-5);
  EXPECT_GT(dcol, 1e-4);
}

// The 2dgs model: its explicit surfels and SH coefficients, as they are in the checkpoint.
TEST(SplatPly, SurfelRunExportsParametersWithFullSh) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = report_testing::TinyRoom(dir / "scene");
  report_testing::ShortRun(scene, dir / "run", "2dgs", 10);
  const TrainRunOptions cfg = LoadRunConfig(dir / "run");
  SurfelModel model(cfg.train.surfels);
  {
    // Distinct SH coefficients (the short run leaves the higher bands at 0), written back into the
    // checkpoint, so that the channel-major order is checked.
    torch::serialize::InputArchive a;
    a.load_from(LatestCheckpoint(dir / "run").string());
    model.Load(a);
    torch::NoGradGuard g;
    auto& rest = model.params().Param("features_rest");
    rest.copy_(torch::arange(rest.numel(), torch::kFloat32).reshape(rest.sizes()) * 1e-3);
    torch::serialize::OutputArchive out;
    model.Save(out);
    const fs::path ckpt = LatestCheckpoint(dir / "run");
    out.save_to(ckpt.string());
    WriteCheckpointFingerprint(ckpt);
  }
  const SplatCloud s = SplatsFromRun(dir / "run");
  ASSERT_EQ(int64_t(s.size()), model.NumSurfels());
  EXPECT_EQ(s.sh_degree, 3);
  WriteSplatPly(dir / "splats.ply", s);
  const auto ply = ReadFloatPly(dir / "splats.ply");
  EXPECT_EQ(ply.names.size(), 17u + 45u);
  const torch::Tensor xyz = model.params().Param("xyz");
  const torch::Tensor dc = model.params().Param("features_dc");
  const torch::Tensor op = model.params().Param("opacity");
  const torch::Tensor sc = model.params().Param("scaling");
  const torch::Tensor rest = model.params().Param("features_rest");
  for (int64_t i : {int64_t(0), model.NumSurfels() / 2, model.NumSurfels() - 1}) {
    EXPECT_FLOAT_EQ(ply.At(i, "x"), xyz[i][0].item<float>());
    EXPECT_FLOAT_EQ(ply.At(i, "f_dc_2"), dc[i][0][2].item<float>());
    EXPECT_FLOAT_EQ(ply.At(i, "opacity"), op[i][0].item<float>());
    EXPECT_FLOAT_EQ(ply.At(i, "scale_1"), sc[i][1].item<float>());
    // Channel-major: f_rest_{c * 15 + k} = features_rest[i][k][c].
    EXPECT_FLOAT_EQ(ply.At(i, "f_rest_17"), rest[i][2][1].item<float>());
  }
}

}  // namespace
}  // namespace atlasgs
