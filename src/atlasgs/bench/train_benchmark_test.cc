#include "atlasgs/bench/train_benchmark.h"

#include <gtest/gtest.h>

#include "atlasgs/synth/dataset.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

std::string ErrorOf(const TrainBenchmarkOptions& o) {
  try {
    RunTrainBenchmark(o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TrainBenchmark, PhasesCoverTheIterationAndTheRasterizerIsTimedBothWays) {
  const fs::path room = MakeTestDir() / "room";
  GenerateDataset(SmallSceneOptions(SynthSceneType::kRoom), room);
  TrainBenchmarkOptions o;
  o.scene = room;
  o.preset = "test";
  o.warmup = 3;
  o.iterations = 12;
  o.threads = 1;
  int calls = 0;
  const TrainBenchmarkResult r = RunTrainBenchmark(o, [&](int done, int total) {
    EXPECT_EQ(done, ++calls);
    EXPECT_EQ(total, 15);
  });
  EXPECT_EQ(calls, 15);
  EXPECT_EQ(r.first_iteration, 4);
  EXPECT_EQ(r.last_iteration, 15);
  EXPECT_EQ(r.threads, 1);
  EXPECT_GT(r.surfels_median, 0);
  EXPECT_GT(r.pixel_pairs_median, r.surfels_median);  // a visible surfel covers pixels
  EXPECT_GT(r.anchors_at_end, 0);
  EXPECT_GT(r.peak_rss_bytes, 0);
  for (const char* phase : {"decode_forward", "raster_forward", "losses_forward", "losses_backward", "raster_backward",
                            "decode_backward", "adam", "iteration"})
    EXPECT_GT(r.Phase(phase).median, 0) << phase;
  for (const PhaseTiming& p : r.phases) {
    EXPECT_LE(p.p10, p.median) << p.name;
    EXPECT_LE(p.median, p.p90) << p.name;
    if (p.name != "other") {
      EXPECT_GE(p.p10, 0) << p.name;
    }
  }
  // The phases account for the step: what none of them covers is a small remainder.
  EXPECT_LT(r.Phase("other").mean, 0.2 * r.Phase("iteration").mean);
  EXPECT_GT(r.Phase("other").mean, -0.01);
  EXPECT_EQ(r.ToJson()["phase_order"].size(), r.phases.size());
}

TEST(TrainBenchmark, RunsFromACheckpointAndSaysWhenTheRunHasNoIterationsLeft) {
  const fs::path dir = MakeTestDir();
  GenerateDataset(SmallSceneOptions(SynthSceneType::kRoom), dir / "room");
  TrainRunOptions run;
  run.scene = dir / "room";
  run.run_dir = dir / "run";
  run.train = PresetOptions("test");
  run.train.iterations = 30;
  run.train.checkpoints = {0.5, 1.0};
  RunTraining(run, nullptr, nullptr);

  TrainBenchmarkOptions o;
  o.from_checkpoint = run.run_dir;  // latest: iteration 30, the end
  o.warmup = 1;
  o.iterations = 4;
  EXPECT_NE(ErrorOf(o).find("pass an earlier checkpoint file"), std::string::npos) << ErrorOf(o);

  o.from_checkpoint = run.run_dir / "checkpoints" / "ckpt_000015.pt";
  ASSERT_TRUE(fs::exists(o.from_checkpoint));
  const TrainBenchmarkResult r = RunTrainBenchmark(o);
  EXPECT_EQ(r.first_iteration, 17);
  EXPECT_EQ(r.last_iteration, 20);
  EXPECT_EQ(r.model, "atlasgs");

  o.from_checkpoint = run.run_dir / "checkpoints" / "ckpt_000099.pt";
  EXPECT_NE(ErrorOf(o).find("ckpt_000099.pt: checkpoint or run folder not found"), std::string::npos) << ErrorOf(o);
  o.from_checkpoint.clear();
  o.scene = dir / "nowhere";
  EXPECT_NE(ErrorOf(o).find("nowhere: scene folder not found"), std::string::npos) << ErrorOf(o);
  o.scene = dir / "room";
  o.preset = "test";
  o.iterations = 500;
  EXPECT_NE(ErrorOf(o).find("raise --set iterations=N"), std::string::npos) << ErrorOf(o);
}

}  // namespace
}  // namespace atlasgs
