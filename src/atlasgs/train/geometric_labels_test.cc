#include "atlasgs/train/geometric_labels.h"

#include <gtest/gtest.h>

#include <cmath>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// On a synth room (priors with their default errors: normals ~7 deg, depth with an affine and a 5 %
// low-frequency error) the labels from geometry agree with the GT labels where it matters to the
// Atlanta terms: floor and ceiling pixels are found and hardly anything else is called floor or
// ceiling; walls are found (furniture sides are called wall too, so their precision is not asked).
TEST(GeometricLabels, RecoverTheRoomsFloorCeilingAndWalls) {
  const fs::path dir = MakeTestDir() / "room";
  SynthOptions so;
  so.num_views = 12;
  so.width = 96;
  so.height = 72;
  so.seed = 3;
  GenerateDataset(so, dir);
  const Dataset ds = LoadDataset(dir);
  std::vector<int> all(ds.frames.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  DepthAnchoringOptions ao;
  ao.consensus_rounds = 2;
  ao.smooth_map = true;
  const DepthAnchoring anchoring = AnchorDepthPriors(ds, all, ao);
  const GeometricLabels labels = LabelFromGeometry(ds, anchoring);

  const AtlantaStructure gt = ReadStructureFile(dir / "gt" / "structure.txt");
  EXPECT_LT(std::acos(std::min(1.0, labels.gravity.dot(gt.gravity_normal))) * 180 / M_PI, 1.0) << labels.Summary();
  EXPECT_NEAR(labels.floor_height, gt.floor_offset, 0.03) << labels.Summary();
  ASSERT_TRUE(labels.has_ceiling) << labels.Summary();
  EXPECT_NEAR(labels.ceiling_height, gt.ceiling_offset, 0.05) << labels.Summary();

  // Confusion against gt/semantic (0 wall, 1 floor, 2 ceiling, 3 other, 255 nothing).
  int64_t hit[4] = {0}, gt_count[4] = {0}, ours[4] = {0};
  for (size_t v = 0; v < ds.frames.size(); ++v) {
    const ImageU8 g = ReadImage(dir / "gt" / "semantic" / (ds.frames[v].stem + ".png"), 1);
    ASSERT_EQ(labels.labels[v].size(), g.pixels.size());
    for (size_t i = 0; i < g.pixels.size(); ++i) {
      const int t = g.pixels[i], p = labels.labels[v][i];
      if (t > 3 || p > 3) continue;
      ++gt_count[t];
      ++ours[p];
      hit[t] += t == p;
    }
  }
  for (int c : {0, 1, 2}) {
    ASSERT_GT(gt_count[c], 0) << c;
    EXPECT_GT(double(hit[c]) / gt_count[c], 0.85) << "recall of class " << c << "; " << labels.Summary();
  }
  for (int c : {1, 2}) EXPECT_GT(double(hit[c]) / ours[c], 0.95) << "precision of class " << c;
}

// Gravity from upright cameras holds for pitched cameras: x axes horizontal, any pitch.
TEST(GeometricLabels, GravityFromUprightCamerasIgnoresPitch) {
  Dataset ds;
  const Eigen::Vector3d up = Eigen::Vector3d(0.1, 0.2, 1).normalized();
  const Eigen::Vector3d a = up.unitOrthogonal(), b = up.cross(a);
  for (int i = 0; i < 8; ++i) {
    const double yaw = 0.8 * i, pitch = (i % 3 - 1) * 0.6;  // -34, 0, +34 deg
    const Eigen::Vector3d x = std::cos(yaw) * a + std::sin(yaw) * b;             // horizontal right
    const Eigen::Vector3d forward_flat = up.cross(x);                             // horizontal forward
    const Eigen::Vector3d z = std::cos(pitch) * forward_flat - std::sin(pitch) * up;  // looks down for pitch > 0
    const Eigen::Vector3d y = z.cross(x);                                          // down in the image
    Frame f;
    Eigen::Matrix3d world_from_cam;
    world_from_cam << x, y, z;
    f.camera.cam_from_world.rotation = world_from_cam.transpose();
    ds.frames.push_back(f);
  }
  const Eigen::Vector3d g = GravityFromUprightCameras(ds);
  EXPECT_GT(g.dot(up), std::cos(0.1 * M_PI / 180)) << g.transpose();
}

}  // namespace
}  // namespace atlasgs
