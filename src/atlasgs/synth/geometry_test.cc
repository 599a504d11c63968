#include "atlasgs/synth/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "atlasgs/synth/options.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

TEST(SynthOptions, ValidateRejectsBadValues) {
  SynthOptions o;
  EXPECT_NO_THROW(o.Validate());
  o.num_views = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = SynthOptions();
  o.width = 3;
  EXPECT_THROW(o.Validate(), Error);
  o = SynthOptions();
  o.sfm_outlier_fraction = 1.5;
  EXPECT_THROW(o.Validate(), Error);
  EXPECT_THROW(ParseSynthSceneType("castle"), Error);
  EXPECT_THROW(ParsePriorNoiseLevel("loud"), Error);
  EXPECT_EQ(ParsePriorNoiseLevel("strong"), PriorNoiseLevel::kStrong);
  EXPECT_TRUE(PriorNoiseModel::ForLevel(PriorNoiseLevel::kNone).IsExact());
  EXPECT_FALSE(PriorNoiseModel::ForLevel(PriorNoiseLevel::kDefault).IsExact());
  EXPECT_NEAR(PriorNoiseModel::ForLevel(PriorNoiseLevel::kStrong).normal_noise_deg,
              2 * PriorNoiseModel::ForLevel(PriorNoiseLevel::kDefault).normal_noise_deg, 1e-12);
}

void ExpectConsistentMesh(const SynthScene& s) {
  const size_t f = s.triangles.size();
  ASSERT_GT(f, 0u);
  EXPECT_EQ(s.face_normals.size(), f);
  EXPECT_EQ(s.face_labels.size(), f);
  EXPECT_EQ(s.face_materials.size(), f);
  EXPECT_EQ(s.face_u.size(), f);
  for (size_t i = 0; i < f; ++i) {
    const auto& t = s.triangles[i];
    const Eigen::Vector3d n =
        (s.vertices[t[1]] - s.vertices[t[0]]).cross(s.vertices[t[2]] - s.vertices[t[0]]).normalized();
    EXPECT_NEAR(n.dot(s.face_normals[i]), 1.0, 1e-9) << "face " << i;
    EXPECT_LT(s.face_materials[i], static_cast<int>(s.materials.size()));
  }
  EXPECT_NEAR(s.up_in_world.norm(), 1.0, 1e-12);
}

TEST(SynthGeometry, RoomIsAtlantaNotManhattan) {
  const SynthScene s = BuildRoomScene(3);
  ExpectConsistentMesh(s);
  EXPECT_EQ(s.num_walls, static_cast<int>(s.floor_polygon.size()));
  int oblique = 0;
  for (double a : PolygonInteriorAnglesDeg(s.floor_polygon)) oblique += std::abs(a - 90) > 10;
  EXPECT_GE(oblique, 2);
  EXPECT_GE(s.num_pieces, 5);
  EXPECT_LE(s.num_pieces, 8);
  EXPECT_GT(s.ceiling_height, 2.5);
  EXPECT_LT(s.ceiling_height, 2.9);
  // Gravity is tilted: up is not a coordinate axis.
  EXPECT_LT(s.up_in_world.cwiseAbs().maxCoeff(), 0.999);
  // Walls are vertical (normal perpendicular to up); floor normals = up, ceiling normals = -up;
  // floor/ceiling vertices satisfy the plane equations.
  std::set<int> walls_seen;
  for (int f = 0; f < s.NumFaces(); ++f) {
    const Eigen::Vector3d& n = s.face_normals[f];
    const auto& t = s.triangles[f];
    switch (s.face_labels[f]) {
      case kLabelWall:
        EXPECT_NEAR(n.dot(s.up_in_world), 0.0, 1e-9);
        walls_seen.insert(s.face_parts[f]);
        break;
      case kLabelFloor:
        EXPECT_NEAR(n.dot(s.up_in_world), 1.0, 1e-9);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.up_in_world.dot(s.vertices[t[k]]), s.floor_offset, 1e-9);
        break;
      case kLabelCeiling:
        EXPECT_NEAR(n.dot(s.up_in_world), -1.0, 1e-9);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.up_in_world.dot(s.vertices[t[k]]), s.ceiling_offset, 1e-9);
        break;
      default: break;
    }
  }
  EXPECT_EQ(static_cast<int>(walls_seen.size()), s.num_walls);
  // At least three distinct wall directions (not only two orthogonal ones).
  std::vector<Eigen::Vector3d> dirs;
  for (int f = 0; f < s.NumFaces(); ++f) {
    if (s.face_labels[f] != kLabelWall) continue;
    bool known = false;
    for (const auto& d : dirs) known |= std::abs(d.dot(s.face_normals[f])) > 0.996;
    if (!known) dirs.push_back(s.face_normals[f]);
  }
  EXPECT_GE(dirs.size(), 3u);
  EXPECT_NEAR(s.ceiling_offset - s.floor_offset, s.ceiling_height, 1e-9);
}

TEST(SynthGeometry, StreetHasNoCeilingAndManyFacadeDirections) {
  const SynthScene s = BuildStreetScene(5);
  ExpectConsistentMesh(s);
  EXPECT_FALSE(s.has_ceiling);
  EXPECT_EQ(s.ceiling_offset, 0.0);
  EXPECT_GE(s.num_pieces, 6);
  EXPECT_LE(s.num_pieces, 10);
  std::vector<Eigen::Vector3d> dirs;
  for (int f = 0; f < s.NumFaces(); ++f) {
    EXPECT_NE(s.face_labels[f], kLabelCeiling);
    if (s.face_labels[f] != kLabelWall) continue;
    EXPECT_NEAR(s.face_normals[f].dot(s.up_in_world), 0.0, 1e-9);
    bool known = false;
    for (const auto& d : dirs) known |= std::abs(d.dot(s.face_normals[f])) > 0.996;
    if (!known) dirs.push_back(s.face_normals[f]);
  }
  EXPECT_GE(dirs.size(), 3u);  // non-orthogonal facade directions
}

TEST(SynthGeometry, DeterministicForASeed) {
  const SynthScene a = BuildRoomScene(11), b = BuildRoomScene(11), c = BuildRoomScene(12);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) EXPECT_EQ(a.vertices[i], b.vertices[i]);
  EXPECT_TRUE(a.vertices.size() != c.vertices.size() || a.vertices[0] != c.vertices[0]);
}

}  // namespace
}  // namespace atlasgs
