#include "atlasgs/synth/raycaster.h"

#include <gtest/gtest.h>

#include <set>

#include "atlasgs/synth/geometry.h"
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
}

TEST(SynthRender, RoomViewsSeeEveryWallFloorAndCeiling) {
  SynthOptions o;
  o.num_views = 6;
  o.width = 64;
  o.height = 48;
  const SynthScene scene = BuildRoomScene(o.seed);
  const RayCaster caster(scene.vertices, scene.triangles);
  const auto cams = SynthTrajectory(scene, o);
  ASSERT_EQ(cams.size(), 6u);
  std::set<int> parts;
  std::set<int> labels;
  for (const auto& cam : cams) {
    const ViewRender r = RenderView(scene, caster, cam, 2, 1);
    for (size_t p = 0; p < r.face.size(); ++p) {
      ASSERT_GE(r.face[p], 0) << "a room view must not see outside";  // closed room
      parts.insert(scene.face_parts[r.face[p]]);
      labels.insert(r.label[p]);
      // Depth is z along the optical axis: the back-projected point is on the hit face's plane.
      const int x = static_cast<int>(p % r.width), y = static_cast<int>(p / r.width);
      const Eigen::Vector3d x_cam((x + 0.5 - cam.intrinsics.cx) / cam.intrinsics.fx * r.depth[p],
                                  (y + 0.5 - cam.intrinsics.cy) / cam.intrinsics.fy * r.depth[p], r.depth[p]);
      const Eigen::Vector3d x_world = cam.cam_from_world.Inverse() * x_cam;
      const auto& t = scene.triangles[r.face[p]];
      EXPECT_NEAR(scene.face_normals[r.face[p]].dot(x_world - scene.vertices[t[0]]), 0.0, 1e-5);
    }
  }
  for (int wall = 0; wall < scene.num_walls; ++wall) EXPECT_TRUE(parts.count(wall)) << "wall " << wall << " unseen";
  for (int l = 0; l < 4; ++l) EXPECT_TRUE(labels.count(l)) << "label " << l << " unseen";
}

}  // namespace
}  // namespace atlasgs

namespace atlasgs {
namespace {

// Over many seeds: every room camera stands in free space under the ceiling, away from walls and
// furniture, and street cameras stand in the open.
TEST(SynthTrajectory, CamerasStandInFreeSpaceForManySeeds) {
  SynthOptions o;
  o.num_views = 24;
  for (uint64_t seed = 0; seed < 25; ++seed) {
    for (SynthSceneType type : {SynthSceneType::kRoom, SynthSceneType::kStreet}) {
      o.scene = type;
      const SynthScene scene = BuildScene(type, seed);
      const RayCaster caster(scene.vertices, scene.triangles);
      for (const Camera& cam : SynthTrajectory(scene, o)) {
        const Eigen::Vector3d c = cam.Center();
        const RayHit up = caster.Intersect(c, scene.up_in_world);
        if (type == SynthSceneType::kRoom) {
          ASSERT_TRUE(up.Hit());
          EXPECT_EQ(scene.face_labels[up.face], kLabelCeiling) << "seed " << seed << ": camera under furniture";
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
            EXPECT_GT(hit.t, 0.3) << "seed " << seed;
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
