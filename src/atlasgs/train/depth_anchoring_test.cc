#include "atlasgs/train/depth_anchoring.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/interrupt.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

const Dataset& Room() {
  static const Dataset ds = [] {
    const fs::path d = MakeTestDir() / "anchoring_room";
    SynthOptions o;
    o.num_views = 12;
    o.width = 96;
    o.height = 72;
    o.seed = 5;
    GenerateDataset(o, d);
    return LoadDataset(d);
  }();
  return ds;
}

torch::Tensor GtDepth(const Dataset& ds, const Frame& f) {
  const NpyArray arr = ReadNpy(ds.root / "gt" / "depth" / (f.stem + ".npy"));
  std::vector<float> v = arr.ToFloat();
  return torch::from_blob(v.data(), {arr.shape[0], arr.shape[1]}).clone();
}

// Median |target / GT - 1| over the pixels both cover.
double MedianRelativeError(const Dataset& ds, int v, const torch::Tensor& depth) {
  const torch::Tensor gt = GtDepth(ds, ds.frames[v]);
  const torch::Tensor valid = (gt > 0) & (depth > 0);
  return (depth / gt - 1).abs().masked_select(valid).median().item<double>();
}

std::vector<int> AllViews(const Dataset& ds) {
  std::vector<int> v(ds.frames.size());
  for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<int>(i);
  return v;
}

// The room with the odd frames removed from every track: their SfM points are gone, as on the plain
// walls and ceiling of a real capture.
Dataset WithoutOddFrameTracks() {
  Dataset ds = Room();
  for (auto& t : ds.points.tracks) {
    std::vector<uint32_t> kept;
    for (uint32_t f : t)
      if (f % 2 == 0) kept.push_back(f);
    t = kept;
  }
  return ds;
}

TEST(DepthAnchoring, PropagationAnchorsFramesWithoutSfmPointsAsWellAsTheirSfmFits) {
  const Dataset ds = WithoutOddFrameTracks();
  DepthAnchoringOptions o;
  o.propagate = false;
  const DepthAnchoring direct = AnchorDepthPriors(ds, AllViews(ds), o);
  const int n = static_cast<int>(ds.frames.size());
  EXPECT_EQ(direct.by_sfm, n / 2);
  EXPECT_EQ(direct.by_propagation, 0);
  for (int v = 1; v < n; v += 2) EXPECT_FALSE(direct.frames[v].anchored());

  o.propagate = true;
  const DepthAnchoring a = AnchorDepthPriors(ds, AllViews(ds), o);
  EXPECT_EQ(a.by_sfm, n / 2);
  EXPECT_EQ(a.by_propagation, n / 2) << a.Summary();
  EXPECT_GT(a.relative_tolerance, 0.0099);
  // The prior carries a per-image scale of up to +-20 % and a shift of up to +-0.2 m, and a 5 %
  // low-frequency distortion: propagated targets are within that distortion, as the SfM fits are,
  // and at least halve the raw prior's error.
  const Dataset& full = Room();
  const DepthAnchoring reference = AnchorDepthPriors(full, AllViews(full), o);
  for (int v = 1; v < n; v += 2) {
    ASSERT_TRUE(a.frames[v].anchored()) << v;
    EXPECT_GE(a.frames[v].round, 1);
    const double propagated = MedianRelativeError(ds, v, a.frames[v].Target(ds.frames[v]));
    const double raw = MedianRelativeError(ds, v, ds.frames[v].Depth());
    EXPECT_LT(propagated, 0.03) << "frame " << v;
    EXPECT_LT(propagated, 0.5 * raw) << "frame " << v;
    ASSERT_TRUE(reference.frames[v].anchored());
    EXPECT_LT(propagated, MedianRelativeError(full, v, reference.frames[v].Target(full.frames[v])) + 0.01) << "frame " << v;
  }
}

// Median of target / GT - 1 over the pixels both cover (signed: < 0 is in front of the surface).
double MedianSignedError(const Dataset& ds, int v, const torch::Tensor& depth) {
  const torch::Tensor gt = GtDepth(ds, ds.frames[v]);
  const torch::Tensor valid = (gt > 0) & (depth > 0);
  return (depth / gt - 1).masked_select(valid).median().item<double>();
}

// The propagated targets are not pulled towards the cameras by the z-buffer's front layer: over the
// propagated frames their signed error averages out (-0.02 %; the front-layer fit alone: -0.2 %).
TEST(DepthAnchoring, PropagatedTargetsAreNotBiasedTowardsTheCamera) {
  const Dataset ds = WithoutOddFrameTracks();
  const DepthAnchoring a = AnchorDepthPriors(ds, AllViews(ds), {});
  double bias = 0;
  int n = 0;
  for (int v = 1; v < static_cast<int>(ds.frames.size()); v += 2) {
    ASSERT_TRUE(a.frames[v].anchored()) << v;
    bias += MedianSignedError(ds, v, a.frames[v].Target(ds.frames[v]));
    ++n;
  }
  EXPECT_LT(std::abs(bias / n), 0.001) << "mean signed error of the propagated targets " << bias / n;
}

// Consensus with the smooth map: every frame's target closer to the GT than its own affine fit,
// which cannot undo the prior's 5 % low-frequency distortion.
TEST(DepthAnchoring, ConsensusWithSmoothMapsReducesTheTargetsError) {
  const Dataset& ds = Room();
  DepthAnchoringOptions o;
  const DepthAnchoring affine = AnchorDepthPriors(ds, AllViews(ds), o);
  o.consensus_rounds = 2;
  o.smooth_map = true;
  const DepthAnchoring consensus = AnchorDepthPriors(ds, AllViews(ds), o);
  double before = 0, after = 0;
  int smooth = 0;
  for (size_t v = 0; v < ds.frames.size(); ++v) {
    ASSERT_TRUE(consensus.frames[v].anchored()) << v;
    before += MedianRelativeError(ds, static_cast<int>(v), affine.frames[v].Target(ds.frames[v]));
    after += MedianRelativeError(ds, static_cast<int>(v), consensus.frames[v].Target(ds.frames[v]));
    smooth += !consensus.frames[v].map.empty();
  }
  const int n = static_cast<int>(ds.frames.size());
  EXPECT_EQ(smooth, n);
  EXPECT_LT(after, 0.7 * before) << "mean median error " << before / n << " -> " << after / n;
}

TEST(DepthAnchoring, FlagsFarSfmOutliersThatEveryAnchoredFitRejects) {
  Dataset ds = Room();
  // A point 60 m away along the ray through the centre of frame 0, tracked by frames 0 and 1.
  const Frame& f = ds.frames[0];
  const double cx = f.camera.intrinsics.cx, cy = f.camera.intrinsics.cy;
  ds.points.xyz.push_back(f.camera.Center() + 60.0 * f.camera.RayDirectionInWorld(cx, cy));
  ds.points.rgb.push_back({0.5f, 0.5f, 0.5f});
  ds.points.tracks.push_back({0, 1});
  const DepthAnchoring a = AnchorDepthPriors(ds, AllViews(ds), {});
  ASSERT_EQ(a.sfm_outlier.size(), ds.points.size());
  EXPECT_TRUE(a.sfm_outlier.back());
  const int64_t flagged = std::count(a.sfm_outlier.begin(), a.sfm_outlier.end(), 1);
  // The synth cloud moves 2 % of its points 0.1-0.5 m off the surface; little else may be flagged.
  EXPECT_LT(flagged, static_cast<int64_t>(0.05 * ds.points.size())) << flagged;
}

TEST(DepthAnchoring, PriorCloudLiesOnTheSurfaceAndSkipsCellsWithSfmPoints) {
  const Dataset ds = WithoutOddFrameTracks();
  const DepthAnchoring a = AnchorDepthPriors(ds, AllViews(ds), {});
  // Keep only the SfM points of one half of the room's bounding box as "existing".
  std::vector<Eigen::Vector3d> existing;
  const auto [lo, hi] = ds.PointBounds();
  const double mid = 0.5 * (lo.x() + hi.x());
  for (const auto& p : ds.points.xyz)
    if (p.x() < mid) existing.push_back(p);
  PriorCloudOptions o;
  o.cell_size = 0.1;
  const PointCloud cloud = PriorDepthCloud(ds, a, existing, o);
  ASSERT_GT(cloud.size(), 100u);
  ASSERT_EQ(cloud.rgb.size(), cloud.size());
  std::set<std::array<int64_t, 3>> occupied, seen;
  auto key = [&](const Eigen::Vector3d& p) {
    return std::array<int64_t, 3>{static_cast<int64_t>(std::floor(p.x() / o.cell_size)),
                                  static_cast<int64_t>(std::floor(p.y() / o.cell_size)),
                                  static_cast<int64_t>(std::floor(p.z() / o.cell_size))};
  };
  for (const auto& p : existing) occupied.insert(key(p));
  // Each point: one per cell, none in an occupied cell, and on the surface: its depth in the first
  // frame that sees it agrees with the GT depth there.
  std::vector<torch::Tensor> gt_depth;
  for (const Frame& f : ds.frames) gt_depth.push_back(GtDepth(ds, f));
  std::vector<double> errors;
  for (const auto& p : cloud.xyz) {
    const auto k = key(p);
    EXPECT_FALSE(occupied.count(k));
    EXPECT_TRUE(seen.insert(k).second);
    for (size_t v = 0; v < ds.frames.size(); ++v) {
      const Frame& f = ds.frames[v];
      const Eigen::Vector3d q = f.camera.Project(p);
      const int x = static_cast<int>(std::floor(q.x())), y = static_cast<int>(std::floor(q.y()));
      if (!(q.z() > 0) || x < 0 || y < 0 || x >= f.camera.intrinsics.width || y >= f.camera.intrinsics.height) continue;
      const double gt = gt_depth[v][y][x].item<double>();
      if (gt > 0) {
        errors.push_back(std::abs(q.z() / gt - 1));
        break;
      }
    }
  }
  ASSERT_GT(errors.size(), cloud.size() / 2);
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.03);
}

// The floor plane's samples: on the GT floor their depth is the GT depth (the plane is the GT's),
// each lies on the plane, none falls where the prior does not say floor, and the cap holds.
TEST(DepthAnchoring, FloorPlaneSamplesLieOnThePlaneAndMatchTheGtDepthOnTheFloor) {
  const Dataset& ds = Room();
  const AtlantaStructure gt = ReadStructureFile(ds.root / "gt" / "structure.txt");
  int64_t on_floor = 0, total = 0;
  std::vector<double> errors;
  for (const Frame& f : ds.frames) {
    const std::vector<DepthSample> samples = FloorPlaneSamples(f, gt.gravity_normal, gt.floor_offset, 4, 1000);
    const torch::Tensor depth = GtDepth(ds, f);
    const ImageU8 labels = ReadImage(ds.root / "gt" / "semantic" / (f.stem + ".png"), 1);
    const torch::Tensor prob = f.SemanticProb().contiguous();
    const Intrinsics& k = f.camera.intrinsics;
    for (const DepthSample& s : samples) {
      const int x = static_cast<int>(s.x), y = static_cast<int>(s.y);
      EXPECT_GT(prob[y][x][kFloor].item<float>(), 0.5f);
      EXPECT_FLOAT_EQ(static_cast<float>(s.prior), f.Depth()[y][x].item<float>());
      const Eigen::Vector3d cam((s.x - k.cx) / k.fx * s.z, (s.y - k.cy) / k.fy * s.z, s.z);
      const Eigen::Vector3d world = f.camera.cam_from_world.Inverse() * cam;
      EXPECT_NEAR(gt.gravity_normal.dot(world), gt.floor_offset, 1e-9);
      ++total;
      if (labels.pixels[y * k.width + x] != kFloor) continue;
      ++on_floor;
      errors.push_back(std::abs(s.z / depth[y][x].item<float>() - 1));
    }
    EXPECT_LE(FloorPlaneSamples(f, gt.gravity_normal, gt.floor_offset, 4, 7).size(), 7u);
  }
  ASSERT_GT(on_floor, 200);
  // The synth prior's labels are wrong along boundaries (2.5 px) and in blobs (5 %): at 96 x 72 about
  // 81 % of the floor-labelled samples are on the GT floor.
  EXPECT_GT(on_floor, 0.75 * total);
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  EXPECT_LT(errors[errors.size() / 2], 1e-3);
  EXPECT_THROW(FloorPlaneSamples(ds.frames[0], gt.gravity_normal, gt.floor_offset, 0, 10), Error);
}

// The target is computed from the prior on demand; it is the float32 map that was held before: the
// global fit as a float32 tensor op computes it, the smooth map as SmoothAffineMap::Map does.
TEST(DepthAnchoring, TargetIsThePriorThroughItsFitBitForBit) {
  const Dataset& ds = Room();
  DepthAnchoringOptions o;
  const DepthAnchoring affine = AnchorDepthPriors(ds, AllViews(ds), o);
  o.consensus_rounds = 1;
  o.smooth_map = true;
  const DepthAnchoring smooth = AnchorDepthPriors(ds, AllViews(ds), o);
  for (size_t v = 0; v < ds.frames.size(); ++v) {
    const torch::Tensor prior = ds.frames[v].Depth();
    ASSERT_TRUE(affine.frames[v].anchored() && affine.frames[v].map.empty()) << v;
    const DepthAlignment& fit = affine.frames[v].fit;
    const torch::Tensor expected = torch::where(prior > 0, fit.scale * prior + fit.shift, torch::zeros_like(prior));
    const torch::Tensor target = affine.frames[v].Target(ds.frames[v]);
    EXPECT_TRUE(target.equal(expected)) << v;
    EXPECT_EQ(target.data_ptr<float>()[37 * prior.size(1) + 50],
              affine.frames[v].TargetAt(50, 37, ds.frames[v].DepthAt(50, 37)));
    ASSERT_FALSE(smooth.frames[v].map.empty()) << v;
    EXPECT_TRUE(smooth.frames[v].Target(ds.frames[v]).equal(smooth.frames[v].map.Map(prior))) << v;
  }
  EXPECT_FALSE(FrameDepthAnchor{}.Target(ds.frames[0]).defined());
}

// With a pool of two frames per fit (of 11), each frame is fitted against the frames that see most
// of what it sees: the propagated frames are anchored as accurately as with every frame, and the
// consensus still undoes most of the prior's low-frequency distortion.
TEST(DepthAnchoring, APoolLimitKeepsTheFramesThatSeeTheMostOfAFrame) {
  const Dataset sparse = WithoutOddFrameTracks();
  DepthAnchoringOptions o;
  const DepthAnchoring all = AnchorDepthPriors(sparse, AllViews(sparse), o);
  o.max_pool_frames = 2;
  const DepthAnchoring two = AnchorDepthPriors(sparse, AllViews(sparse), o);
  const int n = static_cast<int>(sparse.frames.size());
  EXPECT_EQ(two.by_propagation, n / 2) << two.Summary();
  for (int v = 1; v < n; v += 2) {
    ASSERT_TRUE(two.frames[v].anchored()) << v;
    const double limited = MedianRelativeError(sparse, v, two.frames[v].Target(sparse.frames[v]));
    EXPECT_LT(limited, 0.03) << "frame " << v;
    EXPECT_LT(limited, MedianRelativeError(sparse, v, all.frames[v].Target(sparse.frames[v])) + 0.005) << v;
  }

  const Dataset& ds = Room();
  DepthAnchoringOptions c;
  const DepthAnchoring affine = AnchorDepthPriors(ds, AllViews(ds), c);
  c.consensus_rounds = 2;
  c.smooth_map = true;
  c.max_pool_frames = 2;
  const DepthAnchoring consensus = AnchorDepthPriors(ds, AllViews(ds), c);
  double before = 0, after = 0;
  for (size_t v = 0; v < ds.frames.size(); ++v) {
    before += MedianRelativeError(ds, static_cast<int>(v), affine.frames[v].Target(ds.frames[v]));
    after += MedianRelativeError(ds, static_cast<int>(v), consensus.frames[v].Target(ds.frames[v]));
  }
  EXPECT_LT(after, 0.75 * before) << "mean median error " << before / n << " -> " << after / n;
}

// Ctrl-C or SIGTERM during the set-up (the CLI sets the flag) stops the loading and the anchoring
// with Interrupted, which the CLI reports with exit status 130.
TEST(DepthAnchoring, AnInterruptStopsTheLoadingAndTheAnchoring) {
  const Dataset& ds = Room();
  InterruptFlag() = true;
  try {
    LoadDataset(ds.root);
    ADD_FAILURE() << "loading was not interrupted";
  } catch (const Interrupted& e) {
    EXPECT_NE(std::string(e.what()).find("loading " + ds.root.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(AnchorDepthPriors(ds, AllViews(ds), {}), Interrupted);
  InterruptFlag() = false;
  EXPECT_EQ(AnchorDepthPriors(ds, AllViews(ds), {}).by_sfm, static_cast<int>(ds.frames.size()));
}

TEST(DepthAnchoring, RejectsBadOptions) {
  DepthAnchoringOptions o;
  o.cell_px = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.max_pool_frames = 0;
  EXPECT_THROW(o.Validate(), Error);
  PriorCloudOptions c;
  c.cell_size = 0;
  EXPECT_THROW(c.Validate(), Error);
}

}  // namespace
}  // namespace atlasgs
