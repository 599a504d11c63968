#include "atlasgs/eval/labels.h"

#include <gtest/gtest.h>

#include <functional>

#include "atlasgs/eval/test_meshes.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

void WriteLabels(const fs::path& path, const std::vector<uint8_t>& labels) {
  WriteNpy(path, NpyArray::FromUint8({int64_t(labels.size())}, labels.data()));
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// A unit square of two triangles (vertices 0-3) and a thin sliver (vertex 4) on its edge x = 1, plus a
// vertex no face uses (5).
TriangleMesh SquareAndSliver() {
  TriangleMesh m = testing_meshes::Plane(1, 1.0, 0.0);  // (0,0) (1,0) (0,1) (1,1); faces {0,1,3} {0,3,2}
  m.vertices.emplace_back(1.01, 0.5, 0.0);
  m.vertices.emplace_back(5, 5, 5);
  m.triangles.emplace_back(1, 4, 3);  // area 0.005, shares vertices 1 and 3 with the square
  return m;
}

TEST(VertexLabels, TakeTheLargestAdjacentFace) {
  const TriangleMesh m = SquareAndSliver();
  // Both square triangles have area 0.5: vertex 0 (in both) takes the first, 3 likewise.
  const std::vector<int> labels = VertexLabels(m, {1, 2, 0});
  ASSERT_EQ(labels.size(), 6u);
  EXPECT_EQ(labels[0], 1);
  EXPECT_EQ(labels[1], 1);  // square face 0 (0.5) beats the sliver (0.005)
  EXPECT_EQ(labels[2], 2);  // only in square face 1
  EXPECT_EQ(labels[3], 1);  // faces 0, 1 (equal areas: the first) and the sliver
  EXPECT_EQ(labels[4], 0);  // only the sliver
  EXPECT_EQ(labels[5], kNoLabel);
  EXPECT_THROW(VertexLabels(m, {1, 2}), Error);
}

TEST(ReadFaceLabels, ChecksLengthValuesAndShape) {
  const fs::path dir = MakeTestDir();
  WriteLabels(dir / "ok.npy", {0, 1, 2, 3});
  EXPECT_EQ(ReadFaceLabels(dir / "ok.npy", 4, "gt.ply"), (std::vector<int>{0, 1, 2, 3}));
  const std::string short_msg = ErrorOf([&] { ReadFaceLabels(dir / "ok.npy", 5, "gt.ply"); });
  EXPECT_NE(short_msg.find((dir / "ok.npy").string()), std::string::npos) << short_msg;
  EXPECT_NE(short_msg.find("4 labels"), std::string::npos) << short_msg;
  EXPECT_NE(short_msg.find("has 5 faces"), std::string::npos) << short_msg;
  WriteLabels(dir / "bad.npy", {0, 7});
  EXPECT_NE(ErrorOf([&] { ReadFaceLabels(dir / "bad.npy", 2, "gt.ply"); }).find("label 7"), std::string::npos);
  const float f[2] = {0, 1};
  WriteNpy(dir / "float.npy", NpyArray::FromFloat({2}, f));
  EXPECT_NE(ErrorOf([&] { ReadFaceLabels(dir / "float.npy", 2, "gt.ply"); }).find("integers"), std::string::npos);
  const uint8_t two_d[4] = {0, 1, 2, 3};
  WriteNpy(dir / "2d.npy", NpyArray::FromUint8({2, 2}, two_d));
  EXPECT_NE(ErrorOf([&] { ReadFaceLabels(dir / "2d.npy", 4, "gt.ply"); }).find("1-D"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadFaceLabels(dir / "none.npy", 4, "gt.ply"); }).find("not found"), std::string::npos);
}

TEST(ResolveGtLabels, TheScenesOwnGtOnlyAndAnExplicitFileAlways) {
  const fs::path dir = MakeTestDir();
  fs::create_directories(dir / "scene/gt");
  WriteMeshPly(dir / "scene/gt/mesh.ply", SquareAndSliver());
  WriteMeshPly(dir / "other.ply", SquareAndSliver());
  WriteLabels(dir / "scene/gt/mesh_labels.npy", {0, 1, 3});
  // The scene's GT, named another way: found.
  const GtLabels own = ResolveGtLabels({}, dir / "scene", dir / "scene/gt/../gt/mesh.ply", 3);
  EXPECT_EQ(own.faces, (std::vector<int>{0, 1, 3}));
  EXPECT_NE(own.note.find("automatically"), std::string::npos) << own.note;
  // Another GT mesh, or no scene: none.
  EXPECT_TRUE(ResolveGtLabels({}, dir / "scene", dir / "other.ply", 3).faces.empty());
  EXPECT_TRUE(ResolveGtLabels({}, {}, dir / "scene/gt/mesh.ply", 3).faces.empty());
  // Another face count: left unused, with a note naming both counts.
  const GtLabels mismatch = ResolveGtLabels({}, dir / "scene", dir / "scene/gt/mesh.ply", 4);
  EXPECT_TRUE(mismatch.faces.empty());
  EXPECT_NE(mismatch.note.find("3 labels for the GT's 4 faces"), std::string::npos) << mismatch.note;
  // Given explicitly, a mismatch is an error and a match is used for any GT.
  EXPECT_THROW(ResolveGtLabels(dir / "scene/gt/mesh_labels.npy", {}, dir / "other.ply", 4), Error);
  EXPECT_EQ(ResolveGtLabels(dir / "scene/gt/mesh_labels.npy", {}, dir / "other.ply", 3).faces.size(), 3u);
}

}  // namespace
}  // namespace atlasgs
