#include "atlasgs/train/structure_diagnostics.h"

#include <gtest/gtest.h>

#include "atlasgs/raster/render.h"
#include "atlasgs/raster/synthetic_surfels.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/train/train_options.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// 2 x 5 pixels: walls rendered 10 % too far, the floor at 0.8, 0.9 and 1.0 of the GT, one pixel without
// GT depth (left out), one labelled 255 (no class); no ceiling and no other.
TEST(DepthRatioByClass, PerClassPercentiles) {
  const torch::Tensor gt = torch::tensor({2.f, 2.f, 2.f, 0.f, 2.f, 4.f, 4.f, 4.f, 4.f, 4.f}).view({2, 5});
  const torch::Tensor rendered =
      torch::tensor({2.2f, 2.2f, 2.2f, 7.f, 1.f, 3.2f, 3.6f, 4.0f, 9.f, 4.4f}).view({2, 5});
  const torch::Tensor labels = torch::tensor({0, 0, 0, 0, 255, 1, 1, 1, 255, 0}, torch::kUInt8).view({2, 5});
  DepthRatioByClass r;
  r.Add(rendered, gt, labels);
  const nlohmann::json j = r.ToJson();
  EXPECT_EQ(j["wall"]["pixels"], 4);  // the pixel without GT depth is not counted
  EXPECT_NEAR(j["wall"]["median"].get<double>(), 1.1, 1e-6);
  EXPECT_NEAR(j["wall"]["p10"].get<double>(), 1.1, 1e-6);
  EXPECT_EQ(j["floor"]["pixels"], 3);
  EXPECT_NEAR(j["floor"]["median"].get<double>(), 0.9, 1e-6);
  EXPECT_NEAR(j["floor"]["p10"].get<double>(), 0.82, 1e-6);  // 0.8 + 0.2 x (0.9 - 0.8)
  EXPECT_NEAR(j["floor"]["p90"].get<double>(), 0.98, 1e-6);
  for (const char* c : {"ceiling", "other"}) {
    EXPECT_EQ(j[c]["pixels"], 0) << c;
    EXPECT_TRUE(j[c]["median"].is_null()) << c;
    EXPECT_TRUE(j[c]["p90"].is_null()) << c;
  }
  // A second view adds its pixels.
  r.Add(rendered, gt, labels);
  EXPECT_EQ(r.ToJson()["floor"]["pixels"], 6);
  EXPECT_THROW(r.Add(rendered, gt, labels.view({5, 2})), Error);
}

// A camera turned about all three axes: a wall normal (horizontal in the world) and the floor's
// (up) read in that camera give 0; a floor pixel whose normal is horizontal gives 1; the inverse
// rotation (world_from_cam) would not.
TEST(GravityTilt, ReadsTheNormalsInTheCameraFrame) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ())).toRotationMatrix();
  const Eigen::Vector3d up(0, 0, 1), wall(0.6, 0.8, 0);
  auto cam = [&](const Eigen::Vector3d& w) {
    const Eigen::Vector3d c = r * w;
    return std::vector<float>{float(c.x()), float(c.y()), float(c.z())};
  };
  std::vector<float> n;
  for (const auto& v : {cam(wall), cam(-up), cam(up), cam(wall)}) n.insert(n.end(), v.begin(), v.end());
  const torch::Tensor normals = torch::tensor(n).view({2, 2, 3});
  const torch::Tensor labels = torch::tensor({int64_t(kWall), int64_t(kFloor), int64_t(kCeiling), int64_t(kFloor)}).view({2, 2});
  const torch::Tensor tilt = GravityTilt(normals, r, up, labels).reshape({-1});
  EXPECT_NEAR(tilt[0].item<float>(), 0, 1e-6);
  EXPECT_NEAR(tilt[1].item<float>(), 0, 1e-6);
  EXPECT_NEAR(tilt[2].item<float>(), 0, 1e-6);
  EXPECT_NEAR(tilt[3].item<float>(), 1, 1e-6);
  const torch::Tensor wrong = GravityTilt(normals, r.transpose(), up, labels).reshape({-1});
  EXPECT_GT(wrong[0].item<float>(), 0.1);
  EXPECT_THROW(GravityTilt(normals, r, up, labels.view({4, 1})), Error);
}

// The blend-weight sums add up to the rendered alpha, and each is what the surfel's colour adds to
// the image (C is linear in each colour): checked by rendering with one surfel's red channel at 1.
TEST(SurfelBlendWeights, SumToTheAlphaAndEqualEachSurfelsShareOfTheImage) {
  Camera camera;
  camera.intrinsics = {40, 30, 36.0, 36.0, 19.5, 14.5};
  const SurfelSet set = RandomSurfels(200, camera, 3);
  auto tensor = [](const std::vector<double>& v, int64_t cols) {
    return torch::tensor(v, torch::kFloat64).view({-1, cols}).to(torch::kFloat32);
  };
  DecodedSurfels d;
  d.means = tensor(set.means, 3);
  d.scales = tensor(set.scales, 2);
  d.quats = tensor(set.quats, 4);
  d.opacities = tensor(set.opacities, 1).reshape({-1});
  d.colors = torch::zeros({set.count, 3});
  d.semantics = tensor(set.semantics, 4);
  RasterSettings settings;
  settings.num_threads = 1;
  const torch::Tensor w = SurfelBlendWeights(d, camera, settings);
  ASSERT_EQ(w.size(0), set.count);
  EXPECT_GE(w.min().item<float>(), 0);
  const SurfelTensors st{d.means, d.scales, d.quats, d.opacities, d.colors, d.semantics};
  const double alpha = RenderSurfels(st, camera, settings).alpha.sum().item<double>();
  EXPECT_GT(alpha, 10);
  EXPECT_NEAR(w.sum().item<double>(), alpha, 1e-4 * alpha);
  int checked = 0;
  for (int64_t i = 0; i < set.count && checked < 3; ++i) {
    if (w[i].item<float>() < 1) continue;
    torch::Tensor colors = torch::zeros({set.count, 3});
    colors[i][0] = 1;
    const SurfelTensors one{d.means, d.scales, d.quats, d.opacities, colors, d.semantics};
    EXPECT_NEAR(RenderSurfels(one, camera, settings).color.select(2, 0).sum().item<double>(), w[i].item<double>(),
                1e-4 * w[i].item<double>());
    ++checked;
  }
  EXPECT_EQ(checked, 3);
  DecodedSurfels none;
  none.means = torch::zeros({0, 3});
  EXPECT_EQ(SurfelBlendWeights(none, camera, settings).numel(), 0);  // a view that decodes nothing
}

// On a short run of a tiny synth room (every 8th view held out), the test views' per-class pixel counts
// are those of the GT files: GT depth > 0 and the class in gt/semantic/<stem>.png.
// A short test-preset run of a 9-view 64 x 48 synth room (every 8th view held out) into dir/run.
void TrainTinyRoom(const fs::path& dir, int seed, int iterations, bool sfm_depth) {
  SynthOptions so;
  so.num_views = 9;
  so.width = 64;
  so.height = 48;
  so.seed = seed;
  so.sfm_candidates_per_view = 300;
  GenerateDataset(so, dir / "scene");
  TrainRunOptions run;
  run.scene = dir / "scene";
  run.run_dir = dir / "run";
  run.train = PresetOptions("test");
  run.train.iterations = iterations;
  run.train.checkpoints = {1.0};
  run.train.eval = true;
  run.train.loss.sfm_depth = sfm_depth;
  RunTraining(run, nullptr, nullptr);
}

TEST(StructureDiagnostics, DepthRatioPerClassOfTheTestViews) {
  const fs::path dir = MakeTestDir();
  TrainTinyRoom(dir, 5, 10, false);

  StructureDiagnosticsOptions o;
  o.split = "test";
  const nlohmann::json j = StructureDiagnostics(dir / "run", o);
  ASSERT_TRUE(j.contains("depth")) << j.dump(2);
  const nlohmann::json& d = j["depth"];
  EXPECT_EQ(d["views"], 2);  // views 0 and 8
  EXPECT_EQ(d["ratio_by_class_views"], 2);
  DatasetOptions dopt;
  dopt.load_images = false;
  dopt.load_priors = false;
  const Dataset ds = LoadDataset(dir / "scene", dopt);
  std::vector<int64_t> expected(kNumSemanticClasses, 0);
  for (int v : {0, 8}) {
    const std::vector<float> depth = ReadNpy(dir / "scene/gt/depth" / (ds.frames[v].stem + ".npy")).ToFloat();
    const ImageU8 labels = ReadImage(dir / "scene/gt/semantic" / (ds.frames[v].stem + ".png"), 1);
    ASSERT_EQ(labels.pixels.size(), depth.size());
    for (size_t i = 0; i < depth.size(); ++i)
      if (depth[i] > 0 && labels.pixels[i] < kNumSemanticClasses) ++expected[labels.pixels[i]];
  }
  int64_t total = 0;
  const char* names[] = {"wall", "floor", "ceiling", "other"};
  for (int c = 0; c < kNumSemanticClasses; ++c) {
    const nlohmann::json& r = d["ratio_by_class"][names[c]];
    EXPECT_EQ(r["pixels"].get<int64_t>(), expected[c]) << names[c];
    total += expected[c];
    if (expected[c] == 0) continue;
    EXPECT_GE(r["p10"].get<double>(), 0) << names[c];  // 0 where a short run renders nothing yet
    EXPECT_LE(r["p10"].get<double>(), r["median"].get<double>()) << names[c];
    EXPECT_LE(r["median"].get<double>(), r["p90"].get<double>()) << names[c];
  }
  EXPECT_EQ(total, d["pixels"].get<int64_t>());  // the depth error's pixels, all of them classed in a room
  EXPECT_GT(expected[kWall], 0);
  EXPECT_GT(expected[kFloor], 0);
  // The scene has gt/structure.txt: the rendered normals' tilt per class, in [0, 1].
  ASSERT_TRUE(d.contains("rendered_normal_by_class")) << d.dump(2);
  const nlohmann::json& wall_tilt = d["rendered_normal_by_class"]["wall"];
  if (wall_tilt["pixels"].get<int64_t>() > 0) {
    EXPECT_GE(wall_tilt["p10"].get<double>(), 0);
    EXPECT_LE(wall_tilt["p90"].get<double>(), 1);
  }
  EXPECT_EQ(j["surfel_stats_views"], 7);  // every training view: fewer than 16
  // Weighting by what each surfel shows drops the surfels no pixel sees, never adds any.
  const nlohmann::json& all = j["stats_vs_gt"];
  ASSERT_TRUE(all.contains("by_contribution")) << all.dump(2);
  EXPECT_LE(all["by_contribution"]["walls"].get<int64_t>(), all["walls"].get<int64_t>());
  EXPECT_LE(all["by_contribution"]["floors"].get<int64_t>(), all["floors"].get<int64_t>());
}

// With the anchored depth loss the training views also get the ratio of their metric targets to the
// GT: the synth prior's affine error is undone by the SfM fit, its 5 % distortion is what remains.
TEST(StructureDiagnostics, AnchoredTargetRatioOfTheTrainingViews) {
  const fs::path dir = MakeTestDir();
  TrainTinyRoom(dir, 6, 20, true);  // 20: the shortest run whose growth interval is one iteration
  const nlohmann::json j = StructureDiagnostics(dir / "run");
  ASSERT_TRUE(j["depth"].contains("target_ratio_by_class")) << j.dump(2);
  EXPECT_EQ(j["depth"]["target_ratio_by_class_views"], 7);  // the training views, all anchored
  for (const char* name : {"wall", "floor"}) {
    const nlohmann::json& r = j["depth"]["target_ratio_by_class"][name];
    EXPECT_GT(r["pixels"].get<int64_t>(), 0) << name;
    EXPECT_NEAR(r["median"].get<double>(), 1.0, 0.03) << name;
    EXPECT_GT(r["p10"].get<double>(), 0.9) << name;
    EXPECT_LT(r["p90"].get<double>(), 1.1) << name;
  }
}

}  // namespace
}  // namespace atlasgs
