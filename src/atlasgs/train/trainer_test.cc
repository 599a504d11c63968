#include "atlasgs/train/trainer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "atlasgs/atlanta/structure_estimation.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/train/losses.h"
#include "atlasgs/train/structure_prior.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/train/train_options.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// A small synth room in this test's own folder: CTest runs tests as parallel processes, so a
// folder shared between tests would be rewritten under a running test.
fs::path SmallRoom() {
  const fs::path d = MakeTestDir() / "small_room";
  if (!fs::exists(d / "gt" / "scene.json")) GenerateDataset(SmallSceneOptions(SynthSceneType::kRoom), d);
  return d;
}

// The dataset without the SfM points its semantics lift to the ceiling.
Dataset WithoutCeilingPoints(const Dataset& ds) {
  Dataset out = ds;
  const std::vector<int> classes = LiftSemantics(ds);
  PointCloud kept;
  for (size_t i = 0; i < ds.points.size(); ++i) {
    if (classes[i] == kCeiling) continue;
    kept.xyz.push_back(ds.points.xyz[i]);
    kept.rgb.push_back(ds.points.rgb[i]);
    kept.tracks.push_back(ds.points.tracks[i]);
  }
  out.points = kept;
  return out;
}

// The synth scene's exact depth of a frame, [H, W].
torch::Tensor GtDepth(const Dataset& ds, const Frame& f) {
  const NpyArray arr = ReadNpy(ds.root / "gt" / "depth" / (f.stem + ".npy"));
  std::vector<float> v = arr.ToFloat();
  return torch::from_blob(v.data(), {arr.shape[0], arr.shape[1]}).clone();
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
    q.psnr += Psnr(m.color, f.Image()) / trainer.train_views().size();
    const torch::Tensor gt = GtDepth(ds, f);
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
  // gets more iterations than the anchor model's 120 to show the same kind of progress. At 400 its
  // depth error sat at its starting value (0.39-0.45 m from 0.405, PSNR 13-14 dB, moved by float
  // summation order alone); at 600 it is 0.375-0.382 m and 23.5-24.4 dB for the same variants.
  TrainOptions o = PresetOptions("test");
  o.model = "2dgs";
  o.iterations = 600;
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

// Trains `train` (40 iterations, one checkpoint at the end) on `room` straight into <name>_straight,
// and stopped after `stop` steps then resumed into <name>_interrupted, beside the room; returns both
// run folders.
std::pair<fs::path, fs::path> StraightAndResumed(const fs::path& room, TrainOptions train, const std::string& name,
                                                 int stop) {
  TrainRunOptions a;
  a.scene = room;
  a.train = std::move(train);
  a.train.iterations = 40;
  a.train.checkpoints = {1.0};
  a.run_dir = room.parent_path() / (name + "_straight");
  RunTraining(a, nullptr, nullptr);
  TrainRunOptions b = a;
  b.run_dir = room.parent_path() / (name + "_interrupted");
  b.max_steps = stop;
  const TrainRunResult part = RunTraining(b, nullptr, nullptr);
  EXPECT_TRUE(part.stopped_early);
  EXPECT_EQ(part.final_iteration, stop);
  b.max_steps = 0;
  b.resume = true;
  RunTraining(b, nullptr, nullptr);
  return {a.run_dir, b.run_dir};
}

void ExpectSameModel(const Trainer& ta, const Trainer& tb) {
  ASSERT_EQ(ta.model().NumPrimitives(), tb.model().NumPrimitives());
  for (const auto& name : ta.model().params().Names())
    EXPECT_TRUE(ta.model().params().Param(name).equal(tb.model().params().Param(name))) << name;
}

TEST(Trainer, ResumeEqualsUninterruptedTraining) {
  const TrainOptions options = PresetOptions("test");
  // 23 crosses a densification step on the way (test preset: every 2 its).
  const fs::path room = SmallRoom();  // once: each call starts the test's folder afresh
  const auto [straight, interrupted] = StraightAndResumed(room, options, "plain", 23);
  const Dataset ds = LoadDataset(room);
  Trainer ta(options, ds), tb(options, ds);
  ta.LoadCheckpoint(LatestCheckpoint(straight));
  tb.LoadCheckpoint(LatestCheckpoint(interrupted));
  EXPECT_EQ(ta.iteration(), 40);
  EXPECT_EQ(tb.iteration(), 40);
  ExpectSameModel(ta, tb);
  // The structure (re-fitted at it 7, learned by L3D from 8 and L2D from 20; the interruption at 23
  // falls after both) resumes bit for bit too, and it did move.
  EXPECT_EQ(ta.structure().Raw(), tb.structure().Raw());
  EXPECT_TRUE(ta.structure().params().Param("structure").equal(tb.structure().params().Param("structure")));
  Trainer fresh(options, ds);
  fresh.Initialize();
  EXPECT_NE(ta.structure().Raw(), fresh.structure().Raw());
  EXPECT_TRUE(fs::exists(straight / "structure.txt"));
  const AtlantaStructure exported = ReadStructureFile(straight / "structure.txt");
  EXPECT_LT((exported.gravity_normal - ta.structure().Current().gravity_normal).norm(), 1e-6);
  EXPECT_NEAR(exported.floor_offset, ta.structure().Current().floor_offset, 1e-6);
}

// With the floor-plane re-anchoring (loss.sfm_depth_floor_plane) the targets depend on the plane
// estimated at the start: the checkpoint keeps it, so a resumed run trains against the same targets
// and ends bit for bit where the straight one does.
TEST(Trainer, ResumeWithFloorPlaneAnchoringEqualsUninterruptedTraining) {
  TrainOptions options = PresetOptions("test");
  options.loss.sfm_depth = true;
  options.loss.sfm_depth_floor_plane = true;
  const fs::path room = SmallRoom();
  const auto [straight, interrupted] = StraightAndResumed(room, options, "floor", 23);
  const Dataset ds = LoadDataset(room);
  Trainer ta(options, ds), tb(options, ds), fresh(options, ds);
  const torch::Tensor before = fresh.anchored_depth(fresh.train_views()[0]).clone();  // the first anchoring
  fresh.Initialize();
  ASSERT_TRUE(fresh.structure().floor_measured());
  const torch::Tensor with_floor = fresh.anchored_depth(fresh.train_views()[0]);
  ASSERT_TRUE(before.defined() && with_floor.defined());
  EXPECT_FALSE(before.equal(with_floor));  // the plane's samples changed the fit
  ta.LoadCheckpoint(LatestCheckpoint(straight));
  tb.LoadCheckpoint(LatestCheckpoint(interrupted));
  ExpectSameModel(ta, tb);
  for (int v : ta.train_views()) EXPECT_TRUE(ta.anchored_depth(v).equal(fresh.anchored_depth(v))) << v;
}

// The structure loss terms on the first training view at the last iteration (when every term is on).
std::map<std::string, torch::Tensor> LastIterationStructureTerms(Trainer& t, const Dataset& ds);

// Wall planes (clustered from it 7, every 2 its) are part of the checkpoint: an interrupted run
// resumes onto the same planes, and both plane terms reach the decoded geometry.
// The model's parameters, cloned.
std::map<std::string, torch::Tensor> Snapshot(const Trainer& t) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& name : t.model().params().Names()) out[name] = t.model().params().Param(name).detach().clone();
  return out;
}

TEST(Trainer, NonFiniteStepsAreSkippedAndTooManyInARowStopTheRun) {
  Dataset ds = LoadDataset(SmallRoom());  // not const: the test poisons its depth priors
  TrainOptions options = PresetOptions("test");
  options.growth_schedule.densify_from = 0.5;  // no growth in the window below, which would change the model
  options.max_bad_steps = 3;
  Trainer trainer(options, ds);
  trainer.Initialize();
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(trainer.Step().skipped.empty());
  // An infinite depth prior in every frame: the depth loss is NaN whichever view comes (images are
  // 8-bit, they cannot hold a NaN).
  std::vector<torch::Tensor> depths;
  for (const Frame& f : ds.frames) depths.push_back(f.Depth());
  auto poison = [&] {
    for (Frame& f : ds.frames) f.SetDepth(torch::full_like(f.Depth(), std::numeric_limits<float>::infinity()));
  };
  auto heal = [&] {
    for (size_t i = 0; i < ds.frames.size(); ++i) ds.frames[i].SetDepth(depths[i]);
  };
  poison();
  const auto before = Snapshot(trainer);
  const StepReport bad = trainer.Step();
  EXPECT_EQ(bad.skipped, "loss term depth");
  EXPECT_EQ(bad.skipped_total, 1);
  EXPECT_EQ(trainer.iteration(), 6);
  for (const auto& [name, value] : Snapshot(trainer)) EXPECT_TRUE(value.equal(before.at(name))) << name;
  heal();
  const StepReport good = trainer.Step();
  EXPECT_TRUE(good.skipped.empty());
  EXPECT_EQ(good.skipped_total, 1);
  EXPECT_FALSE(Snapshot(trainer).at("anchor_feat").equal(before.at("anchor_feat")));
  // max_bad_steps = 3 in a row: two are skipped, the third stops with an error naming the term.
  poison();
  EXPECT_EQ(trainer.Step().skipped, "loss term depth");
  EXPECT_EQ(trainer.Step().skipped_total, 3);
  try {
    trainer.Step();
    FAIL() << "no error after 3 bad steps in a row";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("3 steps in a row"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("loss term depth"), std::string::npos) << e.what();
  }
  heal();
}

TEST(Trainer, WallPlanesResumeAndReachTheGeometry) {
  TrainOptions options = PresetOptions("test");
  for (const char* s : {"structure.wall_planes=true", "structure.wall_planes_2d=true", "structure.wall_plane_min_support=0"})
    ApplySetting(options, s);
  const fs::path room = SmallRoom();
  const auto [straight, interrupted] = StraightAndResumed(room, options, "planes", 24);
  const Dataset ds = LoadDataset(room);
  Trainer ta(options, ds), tb(options, ds);
  ta.LoadCheckpoint(LatestCheckpoint(straight));
  tb.LoadCheckpoint(LatestCheckpoint(interrupted));
  ASSERT_FALSE(ta.structure().wall_planes().empty());
  ASSERT_EQ(ta.structure().wall_planes().size(), tb.structure().wall_planes().size());
  for (size_t i = 0; i < ta.structure().wall_planes().size(); ++i) {
    EXPECT_EQ(ta.structure().wall_planes()[i].offset, tb.structure().wall_planes()[i].offset);
    EXPECT_EQ(ta.structure().wall_planes()[i].normal, tb.structure().wall_planes()[i].normal);
  }
  ExpectSameModel(ta, tb);

  for (const char* term : {"wall_plane", "wall_plane_2d"}) {
    ta.model().params().ZeroGrad();
    const auto terms = LastIterationStructureTerms(ta, ds);
    ASSERT_EQ(terms.count(term), 1u) << term;
    ASSERT_GT(terms.at(term).item<double>(), 0) << term;
    terms.at(term).backward();
    const torch::Tensor& g = ta.model().params().Param("offset").grad();
    ASSERT_TRUE(g.defined()) << term;
    EXPECT_GT(g.abs().sum().item<double>(), 0) << term;
  }
}

// Steps through `iterations` and returns, per term name, the iterations where it was reported.
std::map<std::string, std::vector<int>> TermIterations(Trainer& trainer) {
  std::map<std::string, std::vector<int>> seen;
  while (!trainer.Done()) {
    const StepReport r = trainer.Step();
    for (const auto& [name, value] : r.terms) {
      EXPECT_TRUE(std::isfinite(value)) << name << " at " << r.iteration;
      seen[name].push_back(r.iteration);
    }
    if (!r.structure.empty()) seen["refit"].push_back(r.iteration);
  }
  return seen;
}

bool Mentions(const std::vector<std::string>& lines, const std::string& text) {
  for (const auto& l : lines)
    if (l.find(text) != std::string::npos) return true;
  return false;
}

TEST(Trainer, StructureTermsFollowTheScheduleAndTheAblationSwitches) {
  const Dataset ds = LoadDataset(SmallRoom());
  TrainOptions o = PresetOptions("test");
  o.iterations = 24;
  ApplySetting(o, "structure.start=0.25");     // re-fit at 6, L3D from 7
  ApplySetting(o, "structure.l2d_from=0.5");  // L2D from 13
  {
    Trainer t(o, ds);
    t.Initialize();
    EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "structure L3D: on, from it 7"));
    EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "structure L2D: on, from it 13"));
    auto seen = TermIterations(t);
    EXPECT_EQ(seen["refit"], std::vector<int>{6});
    ASSERT_FALSE(seen["l3d"].empty());
    EXPECT_EQ(seen["l3d"].front(), 7);
    ASSERT_FALSE(seen["l2d"].empty());
    EXPECT_EQ(seen["l2d"].front(), 13);
    EXPECT_EQ(seen.count("wall_dir"), 0u);
  }
  TrainOptions off = o;
  ApplySetting(off, "structure.l3d=false");
  {
    Trainer t(off, ds);
    t.Initialize();
    EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "structure L3D: off (structure.l3d=false)"));
    auto seen = TermIterations(t);
    EXPECT_EQ(seen.count("l3d"), 0u);
    EXPECT_FALSE(seen["l2d"].empty());
  }
  ApplySetting(off, "structure.l2d=false");
  {
    Trainer t(off, ds);
    t.Initialize();
    auto seen = TermIterations(t);
    EXPECT_EQ(seen.count("l3d") + seen.count("l2d"), 0u);
  }
  // Fixed planes: with the losses on and no re-fit, the structure stays at the dataset's estimate.
  TrainOptions fixed = o;
  ApplySetting(fixed, "structure.learnable=false");
  ApplySetting(fixed, "structure.refit=false");
  {
    Trainer t(fixed, ds);
    t.Initialize();
    EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "structure planes learnable: off (structure.learnable=false"));
    const auto before = t.structure().Raw();
    auto seen = TermIterations(t);
    EXPECT_FALSE(seen["l3d"].empty());
    EXPECT_EQ(t.structure().Raw(), before);
  }
}

TEST(Trainer, RefitOnlyMissingKeepsMeasuredPlanesAndFillsAMissingCeiling) {
  const Dataset ds = LoadDataset(SmallRoom());
  TrainOptions o = PresetOptions("test");
  o.iterations = 80;
  ApplySetting(o, "structure.start=0.75");  // re-fit at 60
  ApplySetting(o, "structure.learnable=false");
  ApplySetting(o, "structure.refit_only_missing=true");
  {
    // The SfM cloud measures floor and ceiling: the re-fit is skipped and the planes stay.
    Trainer t(o, ds);
    t.Initialize();
    EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "only planes not measured at the start (floor measured, ceiling measured)"));
    const auto before = t.structure().Raw();
    TermIterations(t);
    EXPECT_EQ(t.structure().Raw(), before);
  }
  {
    // Without its ceiling points the SfM estimate has no ceiling; the re-fit runs for the ceiling and
    // keeps the measured floor (atlanta.StructureRefit.KeepFloorRefitsOnlyTheCeiling checks the
    // ceiling it finds on surfels of known planes).
    const Dataset no_ceiling = WithoutCeilingPoints(ds);
    Trainer t(o, no_ceiling);
    t.Initialize();
    ASSERT_FALSE(t.structure().Current().has_ceiling);
    const auto before = t.structure().Raw();
    auto seen = TermIterations(t);
    EXPECT_EQ(seen["refit"], std::vector<int>{60});
    const auto after = t.structure().Raw();
    for (int i = 0; i < 4; ++i) EXPECT_EQ(after[i], before[i]) << i;
    // With structure.prior_planes the ceiling comes from the anchored depth priors at the start.
    TrainOptions prior = o;
    ApplySetting(prior, "structure.prior_planes=true");
    Trainer p(prior, no_ceiling);
    p.Initialize();
    ASSERT_TRUE(p.structure().Current().has_ceiling);
    const AtlantaStructure gt = ReadStructureFile(ds.root / "gt" / "structure.txt");
    EXPECT_NEAR(p.structure().Current().ceiling_offset, gt.ceiling_offset, 0.1);
  }
}

// structure.learn_measured_planes=false: the planes measured at the start stay where they were
// measured, a ceiling the re-fit found is learned.
TEST(Trainer, OnlyPlanesNotMeasuredAtTheStartAreLearned) {
  const Dataset ds = LoadDataset(SmallRoom());
  TrainOptions o = PresetOptions("test");
  o.iterations = 80;
  ApplySetting(o, "structure.start=0.5");  // re-fit at 40, then 40 learning steps
  ApplySetting(o, "structure.refit_only_missing=true");
  ApplySetting(o, "structure.learn_measured_planes=false");
  {
    // Floor and ceiling measured by the SfM cloud: nothing moves although L3D runs.
    Trainer t(o, ds);
    t.Initialize();
    EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "gravity and floor held, ceiling held"));
    const auto before = t.structure().Raw();
    auto seen = TermIterations(t);
    EXPECT_FALSE(seen["l3d"].empty());
    EXPECT_EQ(t.structure().Raw(), before);
  }
  // Without its ceiling points the start measures the floor only; a ceiling set later (as the re-fit
  // does) takes the optimiser's step, the measured gravity and floor do not.
  const Dataset no_ceiling = WithoutCeilingPoints(ds);
  StructurePrior prior(o, no_ceiling);
  prior.Initialize();
  ASSERT_FALSE(prior.Current().has_ceiling);
  AtlantaStructure with_ceiling = prior.Current();
  with_ceiling.has_ceiling = true;
  with_ceiling.ceiling_offset = with_ceiling.floor_offset - 2.5;
  prior.Set(with_ceiling);
  EXPECT_EQ(prior.Learned(), (std::array<bool, 5>{false, false, false, false, true}));
  const auto before = prior.Raw();
  prior.Prepare(o.iterations - 1);
  prior.params().Param("structure").mutable_grad() = torch::ones({5});
  prior.Step();
  const auto after = prior.Raw();
  for (int i = 0; i < 4; ++i) EXPECT_EQ(after[i], before[i]) << i;
  EXPECT_LT(after[4], before[4] - 1e-4) << "the ceiling found after the start was not learned";
  // With every plane learnable (the reference) the same step moves them all.
  TrainOptions reference = o;
  ApplySetting(reference, "structure.learn_measured_planes=true");
  StructurePrior all(reference, no_ceiling);
  all.Initialize();
  all.Set(with_ceiling);
  all.Prepare(o.iterations - 1);
  all.params().Param("structure").mutable_grad() = torch::ones({5});
  all.Step();
  for (int i = 0; i < 5; ++i) EXPECT_NE(all.Raw()[i], before[i]) << i;
}

// structure.planes_from_render: a ceiling given 15 cm off the truth comes back to the rendered
// surface when due (it 240, 270, 300), without the surfel re-fit; the floor, which this small room's
// model labels in barely 100 rendered pixels by then (its views look at the walls), either stays
// where it was given or moves toward the truth (which of the two depends on float summation order:
// the fused losses moved it); the gravity stays, and the planes take no gradient step.
TEST(Trainer, PlanesFromRenderFollowTheRenderedCeiling) {
  Dataset ds = LoadDataset(SmallRoom());
  const AtlantaStructure gt = ReadStructureFile(ds.root / "gt" / "structure.txt");
  AtlantaStructure wrong = gt;
  wrong.floor_offset += 0.15;
  wrong.ceiling_offset -= 0.15;
  ds.structure = wrong;
  TrainOptions o = PresetOptions("test");
  o.iterations = 300;  // the semantics of the test preset label the ceiling from ~200 its on
  // With the rasterizer's default, clamped low-pass depth the three updates put the ceiling 1.0 and
  // 1.6 cm below and 1.35 cm above the GT (e0ed020's intersection depth: 2.5, 1.8 and 1.0 cm above;
  // the centre's depth: 2.2, 1.5 and 3.1 cm below, past the 3 cm here); this tiny model's rendered
  // ceiling is a few cm off the GT either way.
  for (const char* s : {"structure.start=0.8", "structure.wall_directions_interval=0.1", "structure.refit=false",
                        "structure.planes_from_render=true"})
    ApplySetting(o, s);
  Trainer t(o, ds);
  t.Initialize();
  EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "structure planes learnable: off (structure.planes_from_render"));
  EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "structure planes from the rendered surface: on"));
  std::vector<int> updates;
  while (!t.Done())
    if (!t.Step().structure.empty()) updates.push_back(t.iteration());
  EXPECT_EQ(updates, (std::vector<int>{240, 270, 300}));
  const AtlantaStructure s = t.structure().Current();
  EXPECT_NEAR(s.ceiling_offset, gt.ceiling_offset, 0.03);
  if (std::abs(s.floor_offset - wrong.floor_offset) > 1e-6) {
    EXPECT_LT(std::abs(s.floor_offset - gt.floor_offset), std::abs(wrong.floor_offset - gt.floor_offset) - 0.03);
  }
  EXPECT_LT((s.gravity_normal - wrong.gravity_normal.normalized()).norm(), 1e-6);
}

TEST(Trainer, SfmAnchoredDepthTargetsAreMetric) {
  const Dataset ds = LoadDataset(SmallRoom());
  TrainOptions o = PresetOptions("test");
  o.iterations = 20;
  ApplySetting(o, "loss.sfm_depth=true");
  Trainer t(o, ds);
  t.Initialize();
  const int n = static_cast<int>(t.train_views().size());
  EXPECT_TRUE(Mentions(t.DescribeLossTerms(), StrCat("sfm-anchored depth: on, from it 0: ", n, "/", n)))
      << t.DescribeLossTerms().back();
  // The prior carries a per-image scale of up to +-20 % and a shift of up to +-0.2 m; anchored, it
  // is within the simulated 5 % low-frequency distortion (+1 % pixel noise) of the true depth.
  double anchored_error = 0, raw_error = 0;
  for (int v : t.train_views()) {
    const Frame& f = ds.frames[v];
    const torch::Tensor target = t.anchored_depth(v);
    ASSERT_TRUE(target.defined()) << f.name;
    const torch::Tensor gt = GtDepth(ds, f);
    const torch::Tensor valid = (gt > 0) & (target > 0);
    const torch::Tensor rel = (target / gt - 1).abs().masked_select(valid);
    EXPECT_LT(rel.median().item<double>(), 0.03) << f.name;
    anchored_error += rel.median().item<double>() / n;
    raw_error += (f.Depth() / gt - 1).abs().masked_select(valid).median().item<double>() / n;
  }
  EXPECT_LT(anchored_error, 0.5 * raw_error);
  auto seen = TermIterations(t);
  EXPECT_EQ(seen["sfm_depth"].size(), 20u);
}

// The structure loss terms on the first training view at the last iteration (when every term is on).
std::map<std::string, torch::Tensor> LastIterationStructureTerms(Trainer& t, const Dataset& ds) {
  const Frame& f = ds.frames[t.train_views()[0]];
  const DecodedSurfels s = t.model().DecodeForView(f.camera);
  const ViewMaps maps = RenderView(s, f.camera, t.raster_settings());
  return t.structure().Losses(t.options().iterations, s, maps, f.camera);
}

TEST(Trainer, StructureLossesReachTheModelAndTheStructure) {
  const Dataset ds = LoadDataset(SmallRoom());
  for (const std::string model : {"atlasgs", "2dgs"}) {
    TrainOptions o = PresetOptions("test");
    o.model = model;
    ApplySetting(o, "structure.wall_directions=true");
    Trainer t(o, ds);
    t.Initialize();
    const auto terms = LastIterationStructureTerms(t, ds);
    ASSERT_EQ(terms.count("l3d") + terms.count("l2d"), 2u) << model;
    (terms.at("l3d") + terms.at("l2d")).backward();
    const torch::Tensor& g = t.structure().params().Param("structure").grad();
    ASSERT_TRUE(g.defined());
    EXPECT_GT(g.slice(0, 0, 4).abs().sum().item<double>(), 0) << model;  // n_raw and d_f
    const std::vector<std::string> reached =
        model == "atlasgs" ? std::vector<std::string>{"offset", "mlp_cov.w2", "mlp_sem.w2", "anchor_sem_feat"}
                           : std::vector<std::string>{"xyz", "rotation", "semantic"};
    for (const auto& name : reached) {
      const torch::Tensor& pg = t.model().params().Param(name).grad();
      ASSERT_TRUE(pg.defined()) << model << " " << name;
      EXPECT_GT(pg.abs().sum().item<double>(), 0) << model << " " << name;
    }
  }
}

// L3D's probability weights train the semantic MLP as in the reference, and not with
// structure.detach_probability; the geometry gets L3D's gradient either way.
TEST(Trainer, DetachedL3dProbabilityLeavesTheSemanticsAlone) {
  const Dataset ds = LoadDataset(SmallRoom());
  for (const bool detach : {false, true}) {
    TrainOptions o = PresetOptions("test");
    ApplySetting(o, "structure.l2d=false");
    ApplySetting(o, std::string("structure.detach_probability=") + (detach ? "true" : "false"));
    Trainer t(o, ds);
    t.Initialize();
    const auto terms = LastIterationStructureTerms(t, ds);
    ASSERT_EQ(terms.size(), 1u);
    terms.at("l3d").backward();
    const torch::Tensor& offset = t.model().params().Param("offset").grad();
    ASSERT_TRUE(offset.defined());
    EXPECT_GT(offset.abs().sum().item<double>(), 0) << detach;
    const torch::Tensor& sem = t.model().params().Param("mlp_sem.w2").grad();
    const double sem_grad = sem.defined() ? sem.abs().sum().item<double>() : 0.0;
    if (detach) {
      EXPECT_EQ(sem_grad, 0.0);
    } else {
      EXPECT_GT(sem_grad, 0.0);
    }
  }
}

TEST(Trainer, StructureOutdoorSceneHasNoCeilingAndTrains) {
  const fs::path d = MakeTestDir() / "street";
  GenerateDataset(SmallSceneOptions(SynthSceneType::kStreet), d);
  // The dataset's structure file without a ceiling (d_c = 0): outdoor mode. (Estimating it from
  // this tiny scene's 128 floor points is unreliable; the estimation has its own tests.)
  fs::copy_file(d / "gt" / "structure.txt", d / "sparse" / "structure_normal.txt");
  const Dataset ds = LoadDataset(d);
  TrainOptions o = PresetOptions("test");
  o.iterations = 16;
  ApplySetting(o, "structure.start=0.25");
  ApplySetting(o, "structure.l2d_from=0.5");
  Trainer t(o, ds);
  t.Initialize();
  EXPECT_FALSE(t.structure().Current().has_ceiling);
  EXPECT_TRUE(Mentions(t.DescribeLossTerms(), "ceiling terms off"));
  auto seen = TermIterations(t);
  EXPECT_FALSE(seen["l3d"].empty());
  EXPECT_FALSE(seen["l2d"].empty());
  EXPECT_EQ(t.structure().Raw()[4], 0.0);
  // Learning keeps gravity near the GT (the re-fit keeps the normal; the losses move it slowly).
  const AtlantaStructure gt = ReadStructureFile(d / "gt" / "structure.txt");
  EXPECT_GT(std::abs(t.structure().Current().gravity_normal.dot(gt.gravity_normal)), std::cos(2 * M_PI / 180));
}

// coarse_until 0.5 of 40 iterations: steps 1-20 render the views at half size, with every prior and
// the depth targets downscaled alike (the sky mask: the next test), the rest at full size; a run
// interrupted in the coarse phase resumes bit for bit.
TEST(Trainer, CoarseToFineTrainsTheFirstStepsOnDownscaledViewsAndResumes) {
  TrainOptions options = PresetOptions("test");
  options.iterations = 40;
  options.coarse_until = 0.5;
  options.loss.sfm_depth = true;
  const fs::path room = SmallRoom();
  {
    const Dataset ds = LoadDataset(room);
    Trainer t(options, ds);
    t.Initialize();
    const Intrinsics& k = ds.frames[0].camera.intrinsics;
    std::set<std::string> coarse_terms;
    while (!t.Done()) {
      const StepReport rep = t.Step();
      ASSERT_TRUE(rep.skipped.empty()) << rep.iteration << ": " << rep.skipped;
      const bool coarse = rep.iteration <= 20;
      EXPECT_EQ(rep.width, coarse ? DownscaledSize(k.width, 2) : k.width) << rep.iteration;
      EXPECT_EQ(rep.height, coarse ? DownscaledSize(k.height, 2) : k.height) << rep.iteration;
      if (coarse)
        for (const auto& [name, value] : rep.terms) coarse_terms.insert(name);
    }
    for (const char* term : {"rgb", "depth", "sfm_depth", "normal_prior", "semantic"})
      EXPECT_TRUE(coarse_terms.count(term)) << term << " not trained in the coarse phase";
    EXPECT_EQ(ds.frames[0].camera.intrinsics.width, k.width);  // the dataset's frames are left as they are
  }
  const auto [straight, interrupted] = StraightAndResumed(room, options, "coarse", 13);
  const Dataset ds = LoadDataset(room);
  Trainer ta(options, ds), tb(options, ds);
  ta.LoadCheckpoint(LatestCheckpoint(straight));
  tb.LoadCheckpoint(LatestCheckpoint(interrupted));
  ExpectSameModel(ta, tb);
}

// The street's sky mask is downscaled with its view: the coarse phase keeps the sky empty too.
TEST(Trainer, CoarseToFineDownscalesTheSkyMask) {
  const fs::path d = MakeTestDir() / "street";
  GenerateDataset(SmallSceneOptions(SynthSceneType::kStreet), d);
  const Dataset ds = LoadDataset(d);
  TrainOptions o = PresetOptions("test");
  o.iterations = 20;  // growth.interval 0.05 needs 20
  o.coarse_until = 0.2;
  Trainer t(o, ds);
  t.Initialize();
  ASSERT_TRUE(t.sky().active());
  int coarse_sky_views = 0;
  while (!t.Done()) {
    const StepReport rep = t.Step();
    ASSERT_TRUE(rep.skipped.empty()) << rep.skipped;
    if (rep.iteration > 4 || !t.sky_masks()[rep.view].defined()) continue;
    ++coarse_sky_views;
    EXPECT_TRUE(rep.terms.count("sky")) << rep.iteration;
    EXPECT_LT(rep.width, ds.frames[rep.view].camera.intrinsics.width);
  }
  EXPECT_GT(coarse_sky_views, 0);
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
