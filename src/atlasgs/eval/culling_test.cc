#include "atlasgs/eval/culling.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "atlasgs/eval/test_meshes.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

using testing_meshes::Append;
using testing_meshes::Box;
using testing_meshes::Plane;
using testing_meshes::Transformed;

// Camera at the origin looking along +z (identity cam_from_world), 80 x 60, fx = fy = 60: the view spans
// |x| < 0.667 z, |y| < 0.5 z.
Camera ForwardCamera() {
  Camera c;
  c.intrinsics = {80, 60, 60, 60, 40, 30};
  return c;
}

// A square of side s centred at (cx, cy) at depth z.
TriangleMesh Square(double s, double cx, double cy, double z, int n = 8) {
  return Transformed(Plane(n, s, 0.0), Eigen::Matrix3d::Identity(), {cx - s / 2, cy - s / 2, z});
}

TEST(FrustumCull, RemovesTrianglesBehindOrOutsideAndKeepsVisibleOnes) {
  const TriangleMesh visible = Square(0.5, 0, 0, 2, 1);          // 2 triangles in view
  const TriangleMesh behind = Square(0.5, 0, 0, -2, 1);          // mirrored behind the camera
  const TriangleMesh outside = Square(0.5, 5, 0, 2, 1);          // beside the frustum
  const TriangleMesh straddling = Square(1.0, 1.5, 0, 2, 1);     // x from 1.0 to 2.0: one edge column inside
  const TriangleMesh all = Append(Append(Append(visible, behind), outside), straddling);
  const TriangleMesh culled = FrustumCull(all, {ForwardCamera()});
  // visible (2) + the straddling triangle(s) with a vertex at x = 1.0 < 1.333 (both share vertex 0 or 2).
  size_t straddle_kept = 0;
  for (const auto& t : culled.triangles) {
    const Eigen::Vector3d c = (culled.vertices[t[0]] + culled.vertices[t[1]] + culled.vertices[t[2]]) / 3;
    EXPECT_GT(c.z(), 0) << "a triangle behind the camera survived";
    EXPECT_LT(c.x(), 3) << "a triangle outside the frustum survived";
    straddle_kept += c.x() > 0.5;
  }
  EXPECT_EQ(culled.triangles.size(), 4u);
  EXPECT_EQ(straddle_kept, 2u);
  // A second camera looking backwards sees the mirrored square.
  Camera back = ForwardCamera();
  back.cam_from_world.rotation = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_EQ(FrustumCull(all, {ForwardCamera(), back}).triangles.size(), 6u);
}

TEST(MeshDepthRenderer, RendersZDepthOfAPlane) {
  const TriangleMesh wall = Square(10, 0, 0, 3);
  Camera c = ForwardCamera();
  c.intrinsics.cx = 31.0;  // off-centre principal point
  std::vector<float> depth;
  MeshDepthRenderer(wall).Render(c, &depth);
  ASSERT_EQ(depth.size(), 80u * 60u);
  for (float d : depth) ASSERT_NEAR(d, 3.0, 1e-5);
}

// Re-fusion keeps what the camera sees and nothing else: geometry behind the camera, outside the
// frustum or hidden behind the visible wall disappears.
TEST(RefuseCull, KeepsVisibleSurfaceOnly) {
  const TriangleMesh visible = Square(1.0, 0, 0, 2, 20);
  const TriangleMesh behind = Square(1.0, 0, 0, -2, 20);
  const TriangleMesh outside = Square(1.0, 6, 0, 2, 20);
  const TriangleMesh hidden = Square(0.4, 0, 0, 2.5, 20);  // behind the visible square
  const TriangleMesh all = Append(Append(Append(visible, behind), outside), hidden);
  const TriangleMesh culled = RefuseCull(all, {ForwardCamera()}, RefuseTsdfOptions());
  ASSERT_GT(culled.vertices.size(), 1000u);
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (const auto& v : culled.vertices) {
    ASSERT_NEAR(v.z(), 2.0, 0.02);
    min_x = std::min(min_x, v.x()), max_x = std::max(max_x, v.x());
    min_y = std::min(min_y, v.y()), max_y = std::max(max_y, v.y());
  }
  // The visible square is reproduced to within about a voxel of its border.
  EXPECT_NEAR(min_x, -0.5, 0.03);
  EXPECT_NEAR(max_x, 0.5, 0.03);
  EXPECT_NEAR(min_y, -0.5, 0.03);
  EXPECT_NEAR(max_y, 0.5, 0.03);
}

TEST(CropToOrientedBox, KeepsInsideScaledGtBox) {
  // GT: a 4 x 3 x 2.5 room (distinct extents, so the PCA box is the room itself), rotated and moved.
  // In its frame the x1.05 box spans x in [-0.1, 4.1], z in [-0.0625, 2.5625].
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX())).toRotationMatrix();
  const Eigen::Vector3d t(1, -2, 0.5);
  const TriangleMesh gt = Transformed(Box({0, 0, 0}, {4, 3, 2.5}), r, t);
  // Vertical squares x = const (y in [1, 2], z in [0.5, 1.5]) and a horizontal one below the floor.
  const Eigen::Matrix3d to_yz = (Eigen::Matrix3d() << 0, 0, 1, 1, 0, 0, 0, 1, 0).finished();  // (a,b,c) -> (c,a,b)
  auto wall_at = [&](double x) { return Transformed(Transformed(Plane(4, 1.0, x), to_yz, {0, 1, 0.5}), r, t); };
  const TriangleMesh inside = wall_at(4.08), outside = wall_at(4.2);
  const TriangleMesh below = Transformed(Square(0.5, 2, 1.5, -0.1), r, t);
  const TriangleMesh pred = Append(Append(Append(gt, inside), outside), below);
  const TriangleMesh culled = CropToOrientedBox(pred, gt, 1.05);
  EXPECT_EQ(culled.triangles.size(), gt.triangles.size() + inside.triangles.size());
  EXPECT_EQ(culled.vertices.size(), gt.vertices.size() + inside.vertices.size());
  // x1.01 reaches x = 4.02 only: the inside wall goes too.
  EXPECT_EQ(CropToOrientedBox(pred, gt, 1.01).triangles.size(), gt.triangles.size());
}

double Area(const TriangleMesh& m) {
  double a = 0;
  for (const auto& t : m.triangles)
    a += 0.5 * (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]).norm();
  return a;
}

// A 10 m wall of two triangles at z = 2 is cut to the camera's footprint on it (2.667 x 2 m) to within
// about one split length; a square hidden behind it and one behind the camera disappear.
TEST(CullToVisible, CutsLargeTrianglesToTheFootprintAndDropsHiddenOnes) {
  const TriangleMesh wall = Square(10, 0, 0, 2, 1);
  const TriangleMesh hidden = Square(0.5, 0.2, 0.1, 3, 1);
  const TriangleMesh behind = Square(0.5, 0, 0, -2, 1);
  VisibilityOptions o;
  o.max_edge = 0.05;
  const TriangleMesh culled = CullToVisible(Append(Append(wall, hidden), behind), {ForwardCamera()}, o);
  ASSERT_FALSE(culled.triangles.empty());
  for (const auto& v : culled.vertices) {
    ASSERT_NEAR(v.z(), 2.0, 1e-12) << "hidden or behind geometry survived";
    EXPECT_LT(std::abs(v.x()), 4.0 / 3 + 2 * o.max_edge);
    EXPECT_LT(std::abs(v.y()), 1.0 + 2 * o.max_edge);
  }
  const double footprint = (8.0 / 3) * 2.0, perimeter = 2 * (8.0 / 3 + 2.0);
  EXPECT_GT(Area(culled), footprint);
  EXPECT_LT(Area(culled), footprint + perimeter * o.max_edge);
  // Unoccluded, the hidden square is kept whole.
  EXPECT_NEAR(Area(CullToVisible(hidden, {ForwardCamera()}, o)), 0.25, 1e-9);
}

// Every piece of the cut names the face it was cut from: its corners lie inside that face (in its
// plane, non-negative barycentric coordinates), so a label per face can follow each piece. Asking for
// the parents changes nothing of the cut.
TEST(CullToVisible, ReportsTheParentFaceOfEachPiece) {
  // The 10 m wall's two triangles (split along a diagonal through the view) and an oblique square.
  const TriangleMesh wall = Square(10, 0, 0, 2, 1);
  const TriangleMesh oblique = Transformed(Square(0.6, 0, 0, 0, 1),
      Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix(), {0.3, -0.2, 1.2});
  const TriangleMesh mesh = Append(wall, oblique);
  VisibilityOptions o;
  o.max_edge = 0.1;
  std::vector<int> parents;
  const TriangleMesh culled = CullToVisible(mesh, {ForwardCamera()}, o, {}, &parents);
  ASSERT_EQ(parents.size(), culled.triangles.size());
  const TriangleMesh plain = CullToVisible(mesh, {ForwardCamera()}, o);
  EXPECT_EQ(plain.triangles, culled.triangles);
  EXPECT_EQ(plain.vertices, culled.vertices);
  std::vector<int> per_parent(mesh.triangles.size(), 0);
  for (size_t t = 0; t < culled.triangles.size(); ++t) {
    ASSERT_GE(parents[t], 0);
    ASSERT_LT(parents[t], int(mesh.triangles.size()));
    ++per_parent[parents[t]];
    const Eigen::Vector3i& f = mesh.triangles[parents[t]];
    for (int k = 0; k < 3; ++k)
      ASSERT_TRUE(testing_meshes::InTriangle(culled.vertices[culled.triangles[t][k]], mesh.vertices[f[0]],
                                             mesh.vertices[f[1]], mesh.vertices[f[2]]))
          << "piece " << t << " of face " << parents[t];
  }
  // Both wall triangles are seen, and the oblique square (in front of the wall) too.
  for (size_t f = 0; f < mesh.triangles.size(); ++f) EXPECT_GT(per_parent[f], 0) << f;
}

// A floor 0.5 m below the camera, 100 m long, seen from z = 1 (where it enters the view) to the depth cut.
TEST(CullToVisible, StopsAtTheDepthCut) {
  const Eigen::Matrix3d to_xz = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, 1, 0).finished();  // (a,b,c) -> (a,c,b)
  const TriangleMesh floor = Transformed(Plane(1, 100.0, 0.5), to_xz, {-50, 0, -50});
  VisibilityOptions o;
  o.depth_cut = 6.0;
  o.max_edge = 0.1;
  const TriangleMesh culled = CullToVisible(floor, {ForwardCamera()}, o);
  ASSERT_FALSE(culled.triangles.empty());
  double min_z = 1e9, max_z = -1e9;
  for (const auto& v : culled.vertices) {
    ASSERT_NEAR(v.y(), 0.5, 1e-12);
    min_z = std::min(min_z, v.z()), max_z = std::max(max_z, v.z());
  }
  EXPECT_NEAR(min_z, 1.0, 2 * o.max_edge);
  EXPECT_NEAR(max_z, 6.0, 2 * o.max_edge);
  EXPECT_THROW(CullToVisible(floor, {}, o), Error);
}

}  // namespace
}  // namespace atlasgs
