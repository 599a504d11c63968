#include "atlasgs/train/trainer.h"

#include <gtest/gtest.h>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/train/losses.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// A small synth room in this test's own folder: CTest runs tests as parallel processes, so a
// folder shared between tests would be rewritten under a running test.
fs::path SmallRoom() {
  const fs::path d = MakeTestDir() / "small_room";
  if (!fs::exists(d / "gt" / "scene.json")) {
    SynthOptions o;
    o.num_views = 10;
    o.width = 80;
    o.height = 60;
    o.seed = 3;
    GenerateDataset(o, d);
  }
  return d;
}

struct Quality {
  double psnr = 0, depth_error = 0;
};

// Mean PSNR and mean |expected depth - GT depth| (m) over the training views.
Quality Evaluate(const Trainer& trainer, const Dataset& ds) {
  torch::NoGradGuard g;
  Quality q;
  double err_sum = 0, err_n = 0;
  for (int v : trainer.train_views()) {
    const Frame& f = ds.frames[v];
    const ViewMaps m = RenderView(trainer.model().DecodeForView(f.camera), f.camera, trainer.raster_settings());
    q.psnr += Psnr(m.color, f.image) / trainer.train_views().size();
    const NpyArray gt_arr = ReadNpy(ds.root / "gt" / "depth" / (f.stem + ".npy"));
    std::vector<float> gt_v = gt_arr.ToFloat();
    const torch::Tensor gt = torch::from_blob(gt_v.data(), {gt_arr.shape[0], gt_arr.shape[1]}).clone();
    const torch::Tensor valid = gt > 0;
    err_sum += (m.depth - gt).abs().masked_select(valid).sum().item<double>();
    err_n += valid.sum().item<double>();
  }
  q.depth_error = err_sum / err_n;
  return q;
}

TEST(Trainer, TestPresetImprovesPsnrAndDepth) {
  const Dataset ds = LoadDataset(SmallRoom());
  Trainer trainer(PresetOptions("test"), ds);
  trainer.Initialize();
  trainer.Step();  // the first iteration's model (one update)
  const Quality first = Evaluate(trainer, ds);
  while (!trainer.Done()) trainer.Step();
  const Quality last = Evaluate(trainer, ds);
  std::cout << "psnr " << first.psnr << " -> " << last.psnr << " dB, depth error " << first.depth_error << " -> "
            << last.depth_error << " m\n";
  EXPECT_GE(last.psnr, first.psnr + 5.0);
  EXPECT_LT(last.depth_error, first.depth_error);
}

TEST(Trainer, ExplicitSurfelBaselineTrains) {
  const Dataset ds = LoadDataset(SmallRoom());
  // Explicit surfels learn through slow per-surfel rates (2DGS's, not the MLPs'), so the baseline
  // gets more iterations than the anchor model's 120 to show the same kind of progress.
  TrainOptions o = PresetOptions("test");
  o.model = "2dgs";
  o.iterations = 400;
  Trainer trainer(o, ds);
  trainer.Initialize();
  trainer.Step();
  const Quality first = Evaluate(trainer, ds);
  while (!trainer.Done()) trainer.Step();
  const Quality last = Evaluate(trainer, ds);
  std::cout << "2dgs psnr " << first.psnr << " -> " << last.psnr << " dB, depth error " << first.depth_error << " -> "
            << last.depth_error << " m, surfels " << trainer.model().NumPrimitives() << "\n";
  EXPECT_GE(last.psnr, first.psnr + 5.0);
  EXPECT_LT(last.depth_error, first.depth_error);
}

TEST(Trainer, ResumeEqualsUninterruptedTraining) {
  const fs::path room = SmallRoom();
  const fs::path dir = room.parent_path();
  TrainRunOptions a;
  a.scene = room;
  a.train = PresetOptions("test");
  a.train.iterations = 40;
  a.train.checkpoints = {1.0};
  a.run_dir = dir / "straight";
  RunTraining(a, nullptr, nullptr);

  TrainRunOptions b = a;
  b.run_dir = dir / "interrupted";
  b.max_steps = 23;  // crosses a densification step on the way (test preset: every 2 its)
  const TrainRunResult part = RunTraining(b, nullptr, nullptr);
  EXPECT_TRUE(part.stopped_early);
  EXPECT_EQ(part.final_iteration, 23);
  b.max_steps = 0;
  b.resume = true;
  RunTraining(b, nullptr, nullptr);

  const Dataset ds = LoadDataset(room);
  Trainer ta(a.train, ds), tb(a.train, ds);
  ta.LoadCheckpoint(LatestCheckpoint(a.run_dir));
  tb.LoadCheckpoint(LatestCheckpoint(b.run_dir));
  EXPECT_EQ(ta.iteration(), 40);
  EXPECT_EQ(tb.iteration(), 40);
  ASSERT_EQ(ta.model().NumPrimitives(), tb.model().NumPrimitives());
  for (const auto& name : ta.model().params().Names())
    EXPECT_TRUE(ta.model().params().Param(name).equal(tb.model().params().Param(name))) << name;
}

TEST(Trainer, SplitHoldsOutEveryEighthView) {
  std::vector<int> train, test;
  SplitViews(17, true, 8, &train, &test);
  EXPECT_EQ(test, (std::vector<int>{0, 8, 16}));
  EXPECT_EQ(train.size(), 14u);
  SplitViews(17, false, 8, &train, &test);
  EXPECT_TRUE(test.empty());
}

}  // namespace
}  // namespace atlasgs
