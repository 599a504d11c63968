#include "atlasgs/atlanta/structure_estimation.h"

#include <gtest/gtest.h>

#include <random>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// Generated in the running test's own folder: CTest runs tests as parallel processes.
fs::path Scene(const std::string& name, SynthSceneType type, PriorNoiseLevel noise) {
  const fs::path dir = MakeTestDir() / name;
  {
    SynthOptions o;
    o.scene = type;
    o.prior_noise = noise;
    o.num_views = 24;
    o.width = 160;
    o.height = 120;
    o.seed = 2;
    GenerateDataset(o, dir);
  }
  return dir;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

TEST(SemanticLifting, MatchesGroundTruthLabelsWithCleanPriors) {
  const fs::path dir = Scene("room_clean", SynthSceneType::kRoom, PriorNoiseLevel::kNone);
  const Dataset ds = LoadDataset(dir);
  const std::vector<int> classes = LiftSemantics(ds);
  int64_t agree = 0, total = 0;
  for (size_t i = 0; i < classes.size(); ++i) {
    if (ds.points.tracks[i].empty()) continue;
    const Frame& f = ds.frames[ds.points.tracks[i][0]];
    const ImageU8 gt = ReadImage(dir / "gt" / "semantic" / (f.stem + ".png"), 1);
    const Eigen::Vector3d p = f.camera.Project(ds.points.xyz[i]);
    const int x = static_cast<int>(p.x()), y = static_cast<int>(p.y());
    if (x < 0 || y < 0 || x >= gt.width || y >= gt.height) continue;
    ++total;
    agree += classes[i] == gt.at(x, y, 0);
  }
  ASSERT_GT(total, 1000);
  const double fraction = static_cast<double>(agree) / total;
  std::cout << "lifted classes agree with GT labels for " << 100 * fraction << "% of " << total << " points\n";
  EXPECT_GE(fraction, 0.95);
}

void ExpectGravityMatchesGt(const fs::path& dir, bool expect_ceiling) {
  const Dataset ds = LoadDataset(dir);
  const AtlantaStructure gt = ReadStructureFile(dir / "gt" / "structure.txt");
  const StructureEstimate est = EstimateStructure(ds, LiftSemantics(ds));
  const double angle = AngleDeg(est.structure.gravity_normal, gt.gravity_normal);
  std::cout << dir.filename() << ": gravity error " << angle << " deg (" << est.gravity_source << "), d_f "
            << est.structure.floor_offset << " vs " << gt.floor_offset << ", d_c " << est.structure.ceiling_offset
            << " vs " << gt.ceiling_offset << "; floor " << est.floor_inliers << "/" << est.floor_points << "\n";
  EXPECT_LT(angle, 1.0);  // same sign convention: up
  EXPECT_EQ(est.gravity_source, "floor RANSAC");
  EXPECT_NEAR(est.structure.floor_offset, gt.floor_offset, 0.05);
  EXPECT_EQ(est.structure.has_ceiling, expect_ceiling);
  if (expect_ceiling) {
    EXPECT_NEAR(est.structure.ceiling_offset, gt.ceiling_offset, 0.05);
  }
}

TEST(StructureEstimation, GravityOnSynthRoomWithinOneDegree) {
  ExpectGravityMatchesGt(Scene("room_default", SynthSceneType::kRoom, PriorNoiseLevel::kDefault), true);
}

TEST(StructureEstimation, GravityOnSynthStreetWithinOneDegreeAndNoCeiling) {
  ExpectGravityMatchesGt(Scene("street_default", SynthSceneType::kStreet, PriorNoiseLevel::kDefault), false);
}

TEST(StructureEstimation, FallbackWithoutFloorPointsUsesWallsAndCameras) {
  const fs::path dir = Scene("room_default", SynthSceneType::kRoom, PriorNoiseLevel::kDefault);
  const Dataset ds = LoadDataset(dir);
  const AtlantaStructure gt = ReadStructureFile(dir / "gt" / "structure.txt");
  std::vector<int> classes = LiftSemantics(ds);
  for (int& c : classes)
    if (c == kFloor) c = kOther;  // delete every floor point
  const StructureEstimate est = EstimateStructure(ds, classes);
  const double angle = AngleDeg(est.structure.gravity_normal, gt.gravity_normal);
  std::cout << "fallback gravity error " << angle << " deg (" << est.gravity_source << ")\n";
  EXPECT_EQ(est.gravity_source, "wall normals + cameras");
  EXPECT_FALSE(est.warnings.empty());
  EXPECT_LT(angle, 2.0);
  EXPECT_TRUE(std::isfinite(est.structure.floor_offset));
}

TEST(StructureEstimation, CeilingFromTheSupplementWhenTheSfmCloudHasNone) {
  const fs::path dir = Scene("room_default", SynthSceneType::kRoom, PriorNoiseLevel::kDefault);
  const Dataset ds = LoadDataset(dir);
  const AtlantaStructure gt = ReadStructureFile(dir / "gt" / "structure.txt");
  std::vector<int> classes = LiftSemantics(ds);
  for (int& c : classes)
    if (c == kCeiling) c = kOther;  // a plain ceiling: SfM triangulates nothing there
  const StructureEstimate none = EstimateStructure(ds, classes);
  EXPECT_FALSE(none.structure.has_ceiling);
  // Points of the depth priors: 200 on the ceiling with a 3 cm spread, 60 mislabelled ones 0.3-1 m
  // below it, and wall points that do not count.
  LabelledPoints more;
  const Eigen::Vector3d n = gt.gravity_normal, u = n.unitOrthogonal(), v = n.cross(u);
  std::mt19937 rng(4);
  std::normal_distribution<double> spread(0, 0.03);
  std::uniform_real_distribution<double> plane(-2, 2), below(0.3, 1.0);
  for (int i = 0; i < 260; ++i) {
    const double h = gt.ceiling_offset - (i < 200 ? spread(rng) : below(rng));
    more.xyz.push_back(h * n + plane(rng) * u + plane(rng) * v);
    more.classes.push_back(kCeiling);
    more.xyz.push_back((gt.ceiling_offset - 1) * n + plane(rng) * u);
    more.classes.push_back(kWall);
  }
  const StructureEstimate est = EstimateStructure(ds, classes, {}, &more);
  ASSERT_TRUE(est.structure.has_ceiling);
  EXPECT_EQ(est.ceiling_source, "depth priors");
  EXPECT_EQ(est.ceiling_points, 260);
  EXPECT_NEAR(est.structure.ceiling_offset, gt.ceiling_offset, 0.01);
  // With the SfM ceiling points the supplement is not used.
  const StructureEstimate sfm = EstimateStructure(ds, LiftSemantics(ds), {}, &more);
  EXPECT_EQ(sfm.ceiling_source, "SfM points");
  EXPECT_TRUE(sfm.floor_measured);
}

TEST(StructureEstimation, CeilingBelowTheCamerasIsNoCeiling) {
  // A street whose depth priors label some road pixels "ceiling" (2-3 cm above the road): the
  // cameras are above that plane, so it is not a ceiling.
  const fs::path dir = Scene("street_default", SynthSceneType::kStreet, PriorNoiseLevel::kDefault);
  const Dataset ds = LoadDataset(dir);
  const AtlantaStructure gt = ReadStructureFile(dir / "gt" / "structure.txt");
  const Eigen::Vector3d n = gt.gravity_normal, u = n.unitOrthogonal(), v = n.cross(u);
  LabelledPoints more;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> plane(-5, 5);
  for (int i = 0; i < 300; ++i) {
    more.xyz.push_back((gt.floor_offset + 0.025) * n + plane(rng) * u + plane(rng) * v);
    more.classes.push_back(kCeiling);
  }
  const StructureEstimate est = EstimateStructure(ds, LiftSemantics(ds), {}, &more);
  EXPECT_FALSE(est.structure.has_ceiling);
  bool warned = false;
  for (const auto& w : est.warnings) warned |= w.find("not a ceiling") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(StructureEstimation, FloorFromTheSupplementWhenTheSfmFloorFitsNoPlane) {
  const fs::path dir = Scene("room_default", SynthSceneType::kRoom, PriorNoiseLevel::kDefault);
  const Dataset ds = LoadDataset(dir);
  const AtlantaStructure gt = ReadStructureFile(dir / "gt" / "structure.txt");
  std::vector<int> classes = LiftSemantics(ds);
  for (int& c : classes)
    if (c == kFloor) c = kOther;
  // Floor-labelled points of the depth priors: 300 on the floor with a 2 cm spread, 100 on furniture
  // tops 0.4-0.8 m above it.
  LabelledPoints more;
  const Eigen::Vector3d n = gt.gravity_normal, u = n.unitOrthogonal(), v = n.cross(u);
  std::mt19937 rng(6);
  std::normal_distribution<double> spread(0, 0.02);
  std::uniform_real_distribution<double> plane(-2, 2), above(0.4, 0.8);
  for (int i = 0; i < 400; ++i) {
    const double h = gt.floor_offset + (i < 300 ? spread(rng) : above(rng));
    more.xyz.push_back(h * n + plane(rng) * u + plane(rng) * v);
    more.classes.push_back(kFloor);
  }
  const StructureEstimate est = EstimateStructure(ds, classes, {}, &more);
  EXPECT_TRUE(est.floor_measured);
  EXPECT_EQ(est.floor_source, "depth priors");
  EXPECT_EQ(est.gravity_source, "floor RANSAC on the depth priors");
  EXPECT_LT(AngleDeg(est.structure.gravity_normal, gt.gravity_normal), 1.0);
  EXPECT_NEAR(est.structure.floor_offset, gt.floor_offset, 0.01);
  EXPECT_TRUE(est.structure.has_ceiling);  // from the SfM cloud's ceiling points
  EXPECT_EQ(est.ceiling_source, "SfM points");
}

// COLMAP on a plain road: most floor-labelled SfM points lie far off the floor, and the few on it
// are biased (here 4 cm above). Their RANSAC plane holds a minority of them; the depth priors'
// floor points hold a majority, and give the floor. A majority-supported SfM floor is kept.
TEST(StructureEstimation, FloorFromTheSupplementWhenMostSfmFloorPointsAreOffThePlane) {
  const fs::path dir = Scene("room_default", SynthSceneType::kRoom, PriorNoiseLevel::kDefault);
  const Dataset clean = LoadDataset(dir);
  const AtlantaStructure gt = ReadStructureFile(dir / "gt" / "structure.txt");
  const std::vector<int> classes = LiftSemantics(clean);
  const Eigen::Vector3d n = gt.gravity_normal, u = n.unitOrthogonal(), v = n.cross(u);
  Dataset ds = clean;
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> off(0.3, 3.0), unit(0, 1);
  int floor_points = 0, moved = 0;
  for (size_t i = 0; i < classes.size(); ++i) {
    if (classes[i] != kFloor) continue;
    ++floor_points;
    Eigen::Vector3d& p = ds.points.xyz[i];
    const bool far = unit(rng) < 0.85;
    moved += far;
    p += (far ? (unit(rng) < 0.5 ? -1 : 1) * off(rng) : 0.04) * n;
  }
  ASSERT_GT(floor_points - moved, 30);  // the biased plane still has RANSAC's minimum support
  LabelledPoints more;
  std::normal_distribution<double> spread(0, 0.01);
  std::uniform_real_distribution<double> plane(-2, 2);
  for (int i = 0; i < 500; ++i) {
    more.xyz.push_back((gt.floor_offset + (i % 5 ? spread(rng) : off(rng))) * n + plane(rng) * u + plane(rng) * v);
    more.classes.push_back(kFloor);
  }
  const StructureEstimate est = EstimateStructure(ds, classes, {}, &more);
  EXPECT_EQ(est.floor_source, "depth priors");
  EXPECT_NEAR(est.structure.floor_offset, gt.floor_offset, 0.01);
  EXPECT_LT(AngleDeg(est.structure.gravity_normal, gt.gravity_normal), 0.5);
  // The clean cloud's floor plane holds nearly all its floor points: kept, although the
  // supplement (here moved 2 cm up) fits a plane too.
  for (auto& p : more.xyz) p += 0.02 * n;
  const StructureEstimate kept = EstimateStructure(clean, classes, {}, &more);
  EXPECT_EQ(kept.floor_source, "SfM points");
  EXPECT_NEAR(kept.structure.floor_offset, gt.floor_offset, 0.005);
}

}  // namespace
}  // namespace atlasgs
