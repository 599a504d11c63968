#include "atlasgs/atlanta/floor_refine.h"

#include <gtest/gtest.h>

#include <cmath>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

// A floor plane 4 cm and 0.3 deg off (what RANSAC on a realistic capture's points gave) comes back to
// the GT from the images alone: the synth street and room with the realistic camera model (sensor
// noise, exposure changes between frames) and soft light, 24 views at 160 x 120.
// `max_tilt_deg`: the tilt the refinement must reach (the street's large road pins it; the room's
// 4 x 3 m floor only loosely: 0.3 deg is 5 mm over its half-width, and the room reaches ~0.2).
void ExpectFloorRecovered(SynthSceneType type, double max_tilt_deg) {
  const fs::path dir = MakeTestDir() / "scene";
  SynthOptions so;
  so.scene = type;
  so.num_views = 24;
  so.width = 160;
  so.height = 120;
  so.seed = 2;
  so.image_noise = ImageNoiseLevel::kRealistic;
  so.lighting = LightingMode::kSoft;
  GenerateDataset(so, dir);
  const Dataset ds = LoadDataset(dir);
  const AtlantaStructure gt = ReadStructureFile(dir / "gt" / "structure.txt");
  std::vector<int> frames(ds.frames.size());
  for (size_t i = 0; i < frames.size(); ++i) frames[i] = static_cast<int>(i);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Frame& f : ds.frames) centre += f.camera.Center() / ds.frames.size();
  // The GT plane through the point below the mean camera centre, turned by 0.3 deg about a
  // horizontal axis through it and raised by 4 cm there.
  const Eigen::Vector3d n = gt.gravity_normal.normalized();
  const Eigen::Vector3d foot = centre - (n.dot(centre) - gt.floor_offset) * n;
  const Eigen::Vector3d tilted = (n + std::tan(0.3 * M_PI / 180) * n.unitOrthogonal()).normalized();
  const double offset = tilted.dot(foot) + 0.04;
  const FloorRefineResult r = RefineFloorPlane(ds, frames, tilted, offset);
  ASSERT_TRUE(r.applied) << r.note;
  EXPECT_GT(r.samples, 500);
  const double error_at_foot = std::abs(n.dot(foot + (r.offset - r.up.dot(foot)) * r.up) - gt.floor_offset);
  EXPECT_LT(error_at_foot, 0.01) << r.note;
  EXPECT_LT(AngleDeg(r.up, n), max_tilt_deg) << r.note;
  EXPECT_LT(r.score_after, r.score_before) << r.note;
}

TEST(FloorRefine, StreetFloorFourCentimetresOffComesBackFromTheImages) {
  ExpectFloorRecovered(SynthSceneType::kStreet, 0.1);
}
TEST(FloorRefine, RoomFloorFourCentimetresOffComesBackFromTheImages) {
  ExpectFloorRecovered(SynthSceneType::kRoom, 0.25);
}

}  // namespace
}  // namespace atlasgs
