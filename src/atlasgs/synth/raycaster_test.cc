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
