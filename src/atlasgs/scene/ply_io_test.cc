#include "atlasgs/scene/ply_io.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"
#include "atlasgs/util/npy.h"  // ReadFileBytes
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

// A full disk (a file-size limit far below the mesh's size): the write is an error naming the file,
// the previous mesh stays as it was, and no temporary file is left. (Open3D's writer, used before,
// reported success after writing the first KB.)
TEST(PlyIo, WriteOnAFullDiskIsAnErrorAndKeepsThePreviousFile) {
  const auto dir = MakeTestDir();
  TriangleMesh small;
  small.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  small.triangles = {{0, 1, 2}};
  WriteMeshPly(dir / "m.ply", small);
  const std::vector<uint8_t> before = ReadFileBytes(dir / "m.ply");
  TriangleMesh big;
  for (int i = 0; i < 3000; ++i) big.vertices.emplace_back(0.01 * i, std::sin(i), 1.0);
  for (int i = 0; i + 2 < 3000; ++i) big.triangles.emplace_back(i, i + 1, i + 2);
  PointCloud cloud;
  cloud.xyz = big.vertices;
  cloud.rgb.assign(cloud.xyz.size(), Eigen::Vector3f(0.2f, 0.4f, 0.6f));

  std::string mesh_error, cloud_error;
  {
    ScopedFileSizeLimit full_disk(4096);
    ASSERT_TRUE(full_disk.ok());
    try {
      WriteMeshPly(dir / "m.ply", big);
    } catch (const Error& e) {
      mesh_error = e.what();
    }
    try {
      WritePointCloudPly(dir / "p.ply", cloud);
    } catch (const Error& e) {
      cloud_error = e.what();
    }
  }

  EXPECT_NE(mesh_error.find("m.ply.tmp: write error (disk full"), std::string::npos) << mesh_error;
  EXPECT_NE(cloud_error.find("p.ply.tmp: write error (disk full"), std::string::npos) << cloud_error;
  EXPECT_EQ(ReadFileBytes(dir / "m.ply"), before);
  EXPECT_FALSE(std::filesystem::exists(dir / "p.ply"));
  EXPECT_FALSE(std::filesystem::exists(TemporaryPathFor(dir / "m.ply")));
  EXPECT_FALSE(std::filesystem::exists(TemporaryPathFor(dir / "p.ply")));
  // Without the limit the same mesh is written and reads back.
  WriteMeshPly(dir / "m.ply", big);
  EXPECT_EQ(ReadMeshPly(dir / "m.ply").triangles.size(), big.triangles.size());
}

void WriteText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

// What other tools write: an ascii PLY with 8-bit colours, an extra vertex property and an element
// we do not use, a quad (split as a fan) and a 2-vertex face (dropped); a big-endian binary file
// with float colours and a uint8 count / int32 index list.
TEST(PlyIo, ReadsAsciiAndBigEndianFilesOfOtherTools) {
  const auto dir = MakeTestDir();
  WriteText(dir / "quad.ply",
            "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nproperty float quality\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
            "element face 2\nproperty list uchar int vertex_indices\nelement edge 1\nproperty int vertex1\n"
            "property int vertex2\nend_header\n"
            "0 0 0 7 255 0 0\n1 0 0 7 0 255 0\n1 1 0 7 0 0 255\n0 1 0.5 7 51 102 153\n4 0 1 2 3\n2 0 1\n0 1\n");
  const TriangleMesh quad = ReadMeshPly(dir / "quad.ply");
  ASSERT_EQ(quad.vertices.size(), 4u);
  ASSERT_EQ(quad.triangles.size(), 2u);
  EXPECT_EQ(quad.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(quad.triangles[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_DOUBLE_EQ(quad.vertices[3].z(), 0.5);
  ASSERT_EQ(quad.vertex_colors.size(), 4u);
  EXPECT_LT((quad.vertex_colors[3] - Eigen::Vector3d(0.2, 0.4, 0.6)).norm(), 1e-12);

  std::string big = "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                    "property double z\nproperty float red\nproperty float green\nproperty float blue\n"
                    "element face 1\nproperty list uchar int vertex_index\nend_header\n";
  auto put = [&](const void* p, size_t n) {
    const char* c = static_cast<const char*>(p);
    for (size_t i = n; i-- > 0;) big.push_back(c[i]);  // host little-endian -> big-endian
  };
  for (int v = 0; v < 3; ++v) {
    for (double x : {1.0 * v, 2.0 * v, -0.25}) put(&x, 8);
    for (float c : {0.25f, 0.5f, 1.0f}) put(&c, 4);
  }
  big.push_back(3);
  for (int32_t i : {2, 1, 0}) put(&i, 4);
  WriteText(dir / "big.ply", big);
  const PointCloud cloud = ReadPointCloudPly(dir / "big.ply");
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_EQ(cloud.xyz[2], Eigen::Vector3d(2, 4, -0.25));
  EXPECT_EQ(cloud.rgb[1], Eigen::Vector3f(0.25f, 0.5f, 1.0f));
  EXPECT_EQ(ReadMeshPly(dir / "big.ply").triangles.at(0), Eigen::Vector3i(2, 1, 0));
}

// Damaged files are errors naming the file and what is wrong, never a crash or an allocation the
// header asks for; the fuzz findings (src/atlasgs/fuzz/regressions/ply_*) read or fail cleanly.
TEST(PlyIo, DamagedFilesAreErrorsThatSayWhatIsWrong) {
  const auto dir = MakeTestDir();
  const std::string head = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                           "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                           "end_header\n";
  std::string verts(36, '\0');
  auto face = [](int a, int b, int c) {
    std::string f(1, '\3');
    for (int32_t i : {a, b, c}) f.append(reinterpret_cast<const char*>(&i), 4);
    return f;
  };
  auto expect_error = [&](const std::string& name, const std::string& text, const std::string& says) {
    WriteText(dir / name, text);
    try {
      ReadMeshPly(dir / name);
      ADD_FAILURE() << name << ": no error";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(name), std::string::npos) << what;
      EXPECT_NE(what.find(says), std::string::npos) << name << ": " << what;
    }
  };
  WriteText(dir / "good.ply", head + verts + face(0, 1, 2));
  EXPECT_EQ(ReadMeshPly(dir / "good.ply").triangles.size(), 1u);
  expect_error("index.ply", head + verts + face(0, 1, 7), "refers to vertex 7 of 3");
  expect_error("negative.ply", head + verts + face(0, -1, 2), "refers to vertex -1 of 3");
  std::string twice = head;
  twice.insert(twice.find("element face"), "element vertex 0\nproperty float x\nproperty float y\nproperty float z\n");
  expect_error("twice.ply", twice + verts + face(0, 1, 2), "more than one vertex element");
  expect_error("truncated.ply", head + verts.substr(0, 20), "declares 3 records");
  expect_error("truncated_face.ply", head + verts + face(0, 1, 2).substr(0, 6), "truncated PLY body (face 0)");
  std::string huge = head;
  huge.replace(huge.find("vertex 3"), 8, "vertex 4000000000");
  expect_error("huge.ply", huge + verts, "declares 4000000000 records");
  const float nan = std::nanf("");
  std::string nan_verts = verts;
  std::memcpy(&nan_verts[4], &nan, 4);
  expect_error("nan.ply", head + nan_verts + face(0, 1, 2), "vertex 0 has a non-finite coordinate");
  expect_error("magic.ply", "PLY\n" + head.substr(4), "not a PLY file");
  expect_error("no_end.ply", "ply\nformat ascii 1.0\nelement vertex 1\n", "without end_header");
  expect_error("ascii.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
               "property float z\nend_header\n0 0 zero\n", "malformed PLY value 'zero'");
  expect_error("type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n",
               "malformed PLY property");
  // An element without properties holds no bytes, however many records it declares (a fuzz-found
  // timeout looped over all of them).
  WriteText(dir / "hollow.ply", "ply\nformat ascii 1.0\nelement junk 1000000000000000000\nelement vertex 1\n"
                                "property float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n");
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(ReadPointCloudPly(dir / "hollow.ply").xyz.at(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  for (const char* harness : {"ply_points", "ply_mesh"}) {
    const std::filesystem::path kept = std::filesystem::path(ATLASGS_SOURCE_DIR) / "src/atlasgs/fuzz/regressions" / harness;
    ASSERT_TRUE(std::filesystem::is_directory(kept)) << kept;
    // Open3D's reader crashed on these; ours reads them or names what is wrong.
    for (const auto& e : std::filesystem::directory_iterator(kept)) {
      for (const bool mesh : {false, true}) {
        try {
          if (mesh) ReadMeshPly(e.path());
          else ReadPointCloudPly(e.path());
        } catch (const Error& err) {
          EXPECT_NE(std::string(err.what()).find(e.path().filename().string()), std::string::npos) << err.what();
        }
      }
    }
  }
}

}  // namespace
}  // namespace atlasgs
