#include "atlasgs/scene/ply_io.h"

#include <gtest/gtest.h>

#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {

TEST(PlyIo, PointCloudRoundTrip) {
  const auto dir = MakeTestDir();
  PointCloud pc;
  for (int i = 0; i < 50; ++i) {
    pc.xyz.emplace_back(0.1 * i, -0.05 * i, 1.0 + 0.001 * i);
    pc.rgb.emplace_back((i % 5) / 4.0f, (i % 7) / 6.0f, 1.0f);
  }
  WritePointCloudPly(dir / "p.ply", pc);
  const PointCloud back = ReadPointCloudPly(dir / "p.ply");
  ASSERT_EQ(back.size(), pc.size());
  for (size_t i = 0; i < pc.size(); ++i) {
    EXPECT_LT((back.xyz[i] - pc.xyz[i]).norm(), 1e-12);
    // Colours travel as 8-bit.
    EXPECT_LT((back.rgb[i] - pc.rgb[i]).cwiseAbs().maxCoeff(), 0.5f / 255 + 1e-6f);
  }
}

TEST(PlyIo, MeshRoundTripAndErrors) {
  const auto dir = MakeTestDir();
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.5}};
  m.triangles = {{0, 1, 2}, {1, 3, 2}};
  m.vertex_colors = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  WriteMeshPly(dir / "m.ply", m);
  const TriangleMesh back = ReadMeshPly(dir / "m.ply");
  ASSERT_EQ(back.vertices.size(), 4u);
  ASSERT_EQ(back.triangles.size(), 2u);
  EXPECT_EQ(back.triangles[1], Eigen::Vector3i(1, 3, 2));
  EXPECT_LT((back.vertices[3] - m.vertices[3]).norm(), 1e-12);
  EXPECT_THROW(ReadMeshPly(dir / "missing.ply"), Error);
  EXPECT_THROW(ReadPointCloudPly(dir / "missing.ply"), Error);
}

}  // namespace
}  // namespace atlasgs
