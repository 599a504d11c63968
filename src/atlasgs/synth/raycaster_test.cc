#include "atlasgs/synth/raycaster.h"

#include <gtest/gtest.h>

#include <set>

#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/noise.h"
#include "atlasgs/synth/render.h"
#include "atlasgs/synth/trajectory.h"

namespace atlasgs {
namespace {

TEST(SynthRayCaster, HitsATriangleAtTheAnalyticDistance) {
  const std::vector<Eigen::Vector3d> v = {{-1, -1, 2}, {1, -1, 2}, {0, 1, 2.5}};
  const RayCaster caster(v, {{0, 1, 2}});
  const Eigen::Vector3d o(0.1, -0.2, 0), d(0.0, 0.1, 1.0);
  const RayHit hit = caster.Intersect(o, d);
  ASSERT_TRUE(hit.Hit());
  EXPECT_EQ(hit.face, 0);
  const Eigen::Vector3d p = o + hit.t * d;
  const Eigen::Vector3d n = (v[1] - v[0]).cross(v[2] - v[0]).normalized();
  EXPECT_NEAR(n.dot(p - v[0]), 0.0, 1e-12);
  EXPECT_FALSE(caster.Intersect(o, -d).Hit());
  EXPECT_FALSE(caster.Intersect(Eigen::Vector3d(5, 0, 0), d).Hit());
  // Occlusion queries agree: blocked only when t_far reaches the triangle.
  EXPECT_TRUE(caster.Occluded(o, d, 1.01 * hit.t));
  EXPECT_FALSE(caster.Occluded(o, d, 0.99 * hit.t));
  EXPECT_FALSE(caster.Occluded(o, -d, 1e9));
}

// The default room (seed 0) and its 6 cameras at 64 x 48.
class SynthRender : public ::testing::Test {
 protected:
  static SynthOptions SmallOptions() {
    SynthOptions o;
    o.num_views = 6;
    o.width = 64;
    o.height = 48;
    return o;
  }
  const SynthOptions options_ = SmallOptions();
  const SynthScene scene_ = BuildRoomScene(options_.seed);
  const RayCaster caster_{scene_.vertices, scene_.triangles};
  const std::vector<Camera> cams_ = SynthTrajectory(scene_, options_);
};

uint64_t Fnv1a(const std::vector<uint8_t>& bytes) {
  uint64_t x = 1469598103934665603ull;
  for (uint8_t b : bytes) x = (x ^ b) * 1099511628211ull;
  return x;
}

// The default options must render what the code before the realism options (synth/options.h)
// rendered: these are the FNV-1a hashes of the pixels of images/00000{0,1}.png of `atlasgs synth
// --views 6 --width 64 --height 48` made by that code (commit 5bd6ef6).
TEST_F(SynthRender, DefaultRenderIsUnchanged) {
  const uint64_t expected[2] = {0xe67a6e5dfdc0289full, 0x40b608678e30d1dbull};
  for (int v = 0; v < 2; ++v) {
    const ViewRender r =
        RenderView(scene_, caster_, cams_[v], RenderSettings(), synth_noise::Hash(options_.seed, 100, v));
    EXPECT_EQ(Fnv1a(r.rgb.pixels), expected[v]) << "view " << v;
  }
}

TEST_F(SynthRender, RoomViewsSeeEveryWallFloorAndCeiling) {
  ASSERT_EQ(cams_.size(), 6u);
  std::set<int> parts;
  std::set<int> labels;
  for (const auto& cam : cams_) {
    const ViewRender r = RenderView(scene_, caster_, cam, 2, 1);
    for (size_t p = 0; p < r.face.size(); ++p) {
      ASSERT_GE(r.face[p], 0) << "a room view must not see outside";  // closed room
      parts.insert(scene_.face_parts[r.face[p]]);
      labels.insert(r.label[p]);
      // Depth is z along the optical axis: the back-projected point is on the hit face's plane.
      const int x = static_cast<int>(p % r.width), y = static_cast<int>(p / r.width);
      const Eigen::Vector3d x_cam((x + 0.5 - cam.intrinsics.cx) / cam.intrinsics.fx * r.depth[p],
                                  (y + 0.5 - cam.intrinsics.cy) / cam.intrinsics.fy * r.depth[p], r.depth[p]);
      const Eigen::Vector3d x_world = cam.cam_from_world.Inverse() * x_cam;
      const auto& t = scene_.triangles[r.face[p]];
      EXPECT_NEAR(scene_.face_normals[r.face[p]].dot(x_world - scene_.vertices[t[0]]), 0.0, 1e-5);
    }
  }
  for (int wall = 0; wall < scene_.num_walls; ++wall) EXPECT_TRUE(parts.count(wall)) << "wall " << wall << " unseen";
  for (int l = 0; l < 4; ++l) EXPECT_TRUE(labels.count(l)) << "label " << l << " unseen";
}

}  // namespace
}  // namespace atlasgs

namespace atlasgs {
namespace {

// Over many seeds: every room camera stands in free space under the ceiling, away from walls and
// furniture, and street cameras stand in the open.
TEST(SynthTrajectory, HandheldViewsFaceWallsAndTheCeilingMoreThanTheLoop) {
  // Per trajectory: the fraction of views whose centre ray hits a wall within 2.2 m, or the ceiling.
  SynthOptions o;
  o.num_views = 80;
  const SynthScene scene = BuildScene(SynthSceneType::kRoom, 0);
  const RayCaster caster(scene.vertices, scene.triangles);
  auto fractions = [&](TrajectoryKind kind) {
    o.trajectory = kind;
    double close_wall = 0, ceiling = 0;
    for (const Camera& cam : SynthTrajectory(scene, o)) {
      const Eigen::Vector3d d = cam.cam_from_world.rotation.transpose() * Eigen::Vector3d::UnitZ();
      const RayHit hit = caster.Intersect(cam.Center(), d);
      if (!hit.Hit()) continue;
      close_wall += scene.face_labels[hit.face] == kLabelWall && hit.t < 2.2;
      ceiling += scene.face_labels[hit.face] == kLabelCeiling;
    }
    return std::make_pair(close_wall / o.num_views, ceiling / o.num_views);
  };
  const auto [loop_wall, loop_ceiling] = fractions(TrajectoryKind::kLoop);
  const auto [hand_wall, hand_ceiling] = fractions(TrajectoryKind::kHandheld);
  std::cout << "views facing a wall within 2.2 m: loop " << loop_wall << ", handheld " << hand_wall
            << "; facing the ceiling: loop " << loop_ceiling << ", handheld " << hand_ceiling << "\n";
  EXPECT_GT(hand_wall, loop_wall + 0.15);
  EXPECT_GT(hand_ceiling, 0.1);
  EXPECT_GE(hand_ceiling, loop_ceiling);
}

TEST(SynthTrajectory, CamerasStandInFreeSpaceForManySeeds) {
  SynthOptions o;
  o.num_views = 24;
  for (uint64_t seed = 0; seed < 25; ++seed) {
    for (int kind = 0; kind < 3; ++kind) {
      const SynthSceneType type = kind == 2 ? SynthSceneType::kStreet : SynthSceneType::kRoom;
      o.scene = type;
      o.trajectory = kind == 1 ? TrajectoryKind::kHandheld : TrajectoryKind::kLoop;
      o.seed = seed;
      const SynthScene scene = BuildScene(type, seed);
      const RayCaster caster(scene.vertices, scene.triangles);
      for (const Camera& cam : SynthTrajectory(scene, o)) {
        const Eigen::Vector3d c = cam.Center();
        const RayHit up = caster.Intersect(c, scene.up_in_world);
        if (type == SynthSceneType::kRoom) {
          ASSERT_TRUE(up.Hit());
          EXPECT_EQ(scene.face_labels[up.face], kLabelCeiling) << "seed " << seed << ": camera under furniture";
          // Neither inside nor against a piece of furniture.
          for (const SolidBox& b : scene.solids)
            EXPECT_FALSE(b.Contains(scene.world_from_local.Inverse() * c)) << "seed " << seed << " kind " << kind;
        } else {
          EXPECT_FALSE(up.Hit()) << "seed " << seed << ": street camera under a roof";
        }
        // Nothing within 0.3 m around the camera, horizontally or below.
        const Eigen::Vector3d a = scene.face_normals[0].cross(scene.up_in_world).normalized();
        const Eigen::Vector3d b = scene.up_in_world.cross(a);
        const std::vector<Eigen::Vector3d> dirs = {a, -a, b, -b, -scene.up_in_world};
        for (const Eigen::Vector3d& d : dirs) {
          const RayHit hit = caster.Intersect(c, d);
          if (hit.Hit()) {
            EXPECT_GT(hit.t, 0.3) << "seed " << seed << " kind " << kind;
          }
        }
        const double height = scene.up_in_world.dot(c) - scene.floor_offset;
        EXPECT_GT(height, 1.0);
      }
    }
  }
}

}  // namespace
}  // namespace atlasgs
