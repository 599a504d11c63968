#include "atlasgs/synth/observable.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "atlasgs/synth/geometry.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

using Vec2 = Eigen::Vector2d;

std::array<double, 4> AreaByLabel(const SynthScene& s) {
  std::array<double, 4> a{};
  for (int f = 0; f < s.NumFaces(); ++f) {
    const auto& t = s.triangles[f];
    a[std::min<int>(s.face_labels[f], 3)] +=
        0.5 * (s.vertices[t[1]] - s.vertices[t[0]]).cross(s.vertices[t[2]] - s.vertices[t[0]]).norm();
  }
  return a;
}

double PolygonArea(const std::vector<Vec2>& p) {
  double a = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const Vec2 &u = p[i], &v = p[(i + 1) % p.size()];
    a += u.x() * v.y() - u.y() * v.x();
  }
  return 0.5 * std::abs(a);
}

std::vector<Vec2> Corners(const SolidBox& b) {
  const Vec2 a(std::cos(b.yaw), std::sin(b.yaw)), c(-std::sin(b.yaw), std::cos(b.yaw));
  return {b.c - b.hx * a - b.hy * c, b.c + b.hx * a - b.hy * c, b.c + b.hx * a + b.hy * c, b.c - b.hx * a + b.hy * c};
}

// Distance of x to the line through p and q.
double LineDistance(const Vec2& p, const Vec2& q, const Vec2& x) {
  const Vec2 e = (q - p).normalized();
  return std::abs(e.x() * (x - p).y() - e.y() * (x - p).x());
}

TEST(ObservableSurface, RoomDropsTheFloorUnderAndTheWallBehindFurniture) {
  const SynthScene scene = BuildRoomScene(0);
  // With an interior angle under 90 degrees, the 3 cm in front of a wall would leave the room near
  // that corner and a strip of wall would go too; this room has none, so the areas below are exact.
  for (double a : PolygonInteriorAnglesDeg(scene.floor_polygon)) ASSERT_GT(a, 90.0);
  const ObservableOptions o;
  const SynthScene obs = ObservableSurface(scene, o);
  const std::array<double, 4> before = AreaByLabel(scene), after = AreaByLabel(obs);

  const double plan = PolygonArea(scene.floor_polygon);
  double footprints = 0, footprint_perimeter = 0, hidden_wall = 0, hidden_wall_perimeter = 0;
  for (const SolidBox& b : scene.solids) {
    if (b.z0 == 0) footprints += 4 * b.hx * b.hy, footprint_perimeter += 4 * (b.hx + b.hy);
    // A side of the box nearer to a wall than the clearance hides the wall behind it (and itself).
    const std::vector<Vec2> c = Corners(b);
    const auto& poly = scene.floor_polygon;
    for (size_t w = 0; w < poly.size(); ++w)
      for (int k = 0; k < 4; ++k) {
        const Vec2 &p = c[k], &q = c[(k + 1) % 4];
        const Vec2 &wp = poly[w], &wq = poly[(w + 1) % poly.size()];
        if (LineDistance(wp, wq, p) < o.clearance && LineDistance(wp, wq, q) < o.clearance) {
          const double len = (q - p).norm(), h = b.z1 - b.z0;
          hidden_wall += len * h;
          hidden_wall_perimeter += 2 * (len + h);
        }
      }
  }
  ASSERT_GT(footprints, 1.0);
  ASSERT_GT(hidden_wall, 1.0) << "the room has a wardrobe against a wall";
  // Leaves along a boundary are kept or dropped whole: the error is at most that band.
  EXPECT_NEAR(after[kLabelFloor], plan - footprints, footprint_perimeter * o.resolution);
  EXPECT_NEAR(after[kLabelCeiling], plan, 1e-6 * plan);
  EXPECT_NEAR(before[kLabelWall] - after[kLabelWall], hidden_wall, hidden_wall_perimeter * o.resolution);
  // Furniture loses its backs and the faces where pieces touch, but most of it stays.
  EXPECT_LT(after[kLabelOther], before[kLabelOther]);
  EXPECT_GT(after[kLabelOther], 0.5 * before[kLabelOther]);
  // Every kept triangle has free space in front of its centroid.
  const Rigid3 local_from_world = scene.world_from_local.Inverse();
  for (int f = 0; f < obs.NumFaces(); ++f) {
    const auto& t = obs.triangles[f];
    const Eigen::Vector3d c = local_from_world * ((obs.vertices[t[0]] + obs.vertices[t[1]] + obs.vertices[t[2]]) / 3);
    ASSERT_FALSE(IsSolid(scene, c + o.clearance * (local_from_world.rotation * obs.face_normals[f]))) << f;
  }
}

TEST(ObservableSurface, StreetDropsTheGroundUnderBuildingsAndKeepsFacadesAndRoofs) {
  const SynthScene scene = BuildStreetScene(0);
  const ObservableOptions o;
  const SynthScene obs = ObservableSurface(scene, o);
  const std::array<double, 4> after = AreaByLabel(obs);
  double footprints = 0, perimeter = 0, facades = 0;
  for (const SolidBox& b : scene.solids) {
    footprints += 4 * b.hx * b.hy;
    perimeter += 4 * (b.hx + b.hy);
    facades += 4 * (b.hx + b.hy) * (b.z1 - b.z0);
  }
  ASSERT_EQ(static_cast<int>(scene.solids.size()), scene.num_pieces);
  EXPECT_NEAR(after[kLabelFloor], PolygonArea(scene.floor_polygon) - footprints, perimeter * o.resolution);
  EXPECT_NEAR(after[kLabelWall], facades, 1e-6 * facades);
  EXPECT_NEAR(after[kLabelOther], footprints, 1e-6 * footprints);  // roofs
  // Only the ground near the buildings is split; the mesh stays small.
  EXPECT_LT(obs.NumFaces(), 400000);
}

TEST(ObservableSurface, RejectsBadOptions) {
  ObservableOptions o;
  o.clearance = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = ObservableOptions();
  o.resolution = -1;
  EXPECT_THROW(ObservableSurface(BuildRoomScene(0), o), Error);
}

}  // namespace
}  // namespace atlasgs
