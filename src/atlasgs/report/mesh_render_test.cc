#include "atlasgs/report/mesh_render.h"

#include <gtest/gtest.h>

#include <cmath>

namespace atlasgs {
namespace {

Camera TestCamera() {
  Camera c;
  c.intrinsics = {64, 48, 100, 100, 32, 24};
  return c;  // at the origin looking down +z
}

// World point at depth z that projects to pixel coordinate (u, v) of TestCamera.
Eigen::Vector3d At(double u, double v, double z) { return {(u - 32) / 100 * z, (v - 24) / 100 * z, z}; }

// A fronto-parallel rectangle spanning pixel coordinates [10, 50] x [10, 40] covers exactly the
// pixels whose centres are inside: columns 10..49, rows 10..39, at its depth.
TEST(MeshRender, RectangleCoversExpectedPixelsAtItsDepth) {
  TriangleMesh m;
  m.vertices = {At(10, 10, 2), At(50, 10, 2), At(50, 40, 2), At(10, 40, 2)};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  const MeshRender r = RenderMesh(m, {}, TestCamera());
  ASSERT_EQ(r.image.width, 64);
  ASSERT_EQ(r.image.height, 48);
  int covered = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const size_t i = size_t(y) * 64 + x;
      const bool inside = x >= 10 && x < 50 && y >= 10 && y < 40;
      ASSERT_EQ(r.face[i] >= 0, inside) << x << "," << y;
      if (!inside) {
        EXPECT_EQ(r.depth[i], 0);
        EXPECT_EQ(r.image.pixels[3 * i], 255);  // white background
        continue;
      }
      ++covered;
      EXPECT_NEAR(r.depth[i], 2.0, 1e-5);
    }
  EXPECT_EQ(covered, 40 * 30);
  // Lambert with the light at the camera: the centre pixel looks straight at the surface.
  const size_t c = size_t(24) * 64 + 32;
  EXPECT_NEAR(r.image.pixels[3 * c], std::lround(0.75 * 255), 1);
}

TEST(MeshRender, NearerTriangleWinsAndColoursInterpolate) {
  TriangleMesh m;
  m.vertices = {At(0, 0, 3), At(64, 0, 3), At(0, 48, 3), At(20, 20, 1), At(40, 20, 1), At(20, 40, 1)};
  m.triangles = {{0, 1, 2}, {3, 4, 5}};
  const std::vector<Eigen::Vector3f> colors = {{1, 0, 0}, {1, 0, 0}, {1, 0, 0}, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  MeshRenderOptions o;
  o.ambient = 1;  // unshaded colours
  const MeshRender r = RenderMesh(m, colors, TestCamera(), o);
  const size_t front = size_t(25) * 64 + 25, back = size_t(5) * 64 + 5;
  EXPECT_EQ(r.face[front], 1);
  EXPECT_NEAR(r.depth[front], 1.0, 1e-5);
  EXPECT_EQ(r.image.pixels[3 * front + 2], 255);
  EXPECT_EQ(r.image.pixels[3 * front + 0], 0);
  EXPECT_EQ(r.face[back], 0);
  EXPECT_NEAR(r.depth[back], 3.0, 1e-5);
  EXPECT_EQ(r.image.pixels[3 * back + 0], 255);
}

// A floor triangle reaching behind the camera is clipped at the near plane, not dropped: the visible
// part has the depth of the plane y = 1 (OpenCV: y down), z = fy / (v - cy).
TEST(MeshRender, ClipsTrianglesCrossingTheNearPlane) {
  TriangleMesh m;
  m.vertices = {{-20, 1, -5}, {20, 1, -5}, {0, 1, 30}};
  m.triangles = {{0, 1, 2}};
  const MeshRender r = RenderMesh(m, {}, TestCamera());
  for (int y : {30, 40, 47}) {
    const size_t i = size_t(y) * 64 + 32;
    ASSERT_EQ(r.face[i], 0) << y;
    EXPECT_NEAR(r.depth[i], 100.0 / (y + 0.5 - 24), 1e-3) << y;
  }
  EXPECT_EQ(r.face[size_t(10) * 64 + 32], -1);  // above the horizon
}

TEST(MeshRender, BackFaceCulling) {
  TriangleMesh m;
  m.vertices = {At(10, 10, 2), At(50, 10, 2), At(10, 40, 2)};
  m.triangles = {{0, 1, 2}};  // winding normal (0, 0, +1): points away from the camera
  MeshRenderOptions o;
  const size_t i = size_t(15) * 64 + 15;
  EXPECT_EQ(RenderMesh(m, {}, TestCamera(), o).face[i], 0);
  o.cull_back_faces = true;
  EXPECT_EQ(RenderMesh(m, {}, TestCamera(), o).face[i], -1);
  m.triangles = {{0, 2, 1}};
  EXPECT_EQ(RenderMesh(m, {}, TestCamera(), o).face[i], 0);
}

TEST(MeshRender, DistanceToMeshIsExact) {
  TriangleMesh plane;
  plane.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  plane.triangles = {{0, 1, 3}, {0, 3, 2}};
  const std::vector<double> d = DistanceToMesh({{0.5, 0.5, 0.3}, {0.2, 0.7, -0.05}, {2, 0.5, 0}}, plane);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_NEAR(d[0], 0.3, 1e-6);
  EXPECT_NEAR(d[1], 0.05, 1e-6);
  EXPECT_NEAR(d[2], 1.0, 1e-6);  // nearest point on the edge x = 1
}

TEST(MeshRender, ErrorColorEnds) {
  EXPECT_TRUE(ErrorColor(0).isApprox(Eigen::Vector3f(0.10f, 0.10f, 0.55f)));
  EXPECT_TRUE(ErrorColor(1).isApprox(Eigen::Vector3f(0.80f, 0.10f, 0.10f)));
  EXPECT_TRUE(ErrorColor(7).isApprox(ErrorColor(1)));
  EXPECT_TRUE(ErrorColor(-1).isApprox(ErrorColor(0)));
}

}  // namespace
}  // namespace atlasgs
