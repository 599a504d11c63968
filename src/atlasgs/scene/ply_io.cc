#include "atlasgs/scene/ply_io.h"

#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/PointCloudIO.h>
#include <open3d/io/TriangleMeshIO.h>

#include "atlasgs/scene/ply_reader.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"  // ReadFileBytes

namespace atlasgs {
namespace fs = std::filesystem;

PointCloud ReadPointCloudPly(const fs::path& path) {
  ATLASGS_CHECK(fs::exists(path), path.string(), ": file not found");
  const PlyContents ply = ParsePly(ReadFileBytes(path), path.string());
  ATLASGS_CHECK(!ply.vertices.empty(), path.string(), ": point cloud has no points");
  PointCloud out;
  out.xyz = ply.vertices;
  for (size_t i = 0; i < ply.vertices.size(); ++i)
    out.rgb.push_back(ply.colors.empty() ? Eigen::Vector3f(0.5f, 0.5f, 0.5f) : Eigen::Vector3f(ply.colors[i].cast<float>()));
  return out;
}

void WritePointCloudPly(const fs::path& path, const PointCloud& cloud) {
  open3d::geometry::PointCloud pc;
  pc.points_ = cloud.xyz;
  for (const auto& c : cloud.rgb) pc.colors_.push_back(c.cast<double>());
  ATLASGS_CHECK(open3d::io::WritePointCloud(path.string(), pc, {true, false, false}), path.string(),
                ": cannot write PLY");
}

TriangleMesh ReadMeshPly(const fs::path& path) {
  ATLASGS_CHECK(fs::exists(path), path.string(), ": file not found");
  PlyContents ply = ParsePly(ReadFileBytes(path), path.string());
  ATLASGS_CHECK(!ply.triangles.empty(), path.string(), ": mesh has no triangles");
  return {std::move(ply.vertices), std::move(ply.triangles), std::move(ply.colors)};
}

void WriteMeshPly(const fs::path& path, const TriangleMesh& mesh) {
  open3d::geometry::TriangleMesh m;
  m.vertices_ = mesh.vertices;
  m.triangles_ = mesh.triangles;
  m.vertex_colors_ = mesh.vertex_colors;
  ATLASGS_CHECK(open3d::io::WriteTriangleMesh(path.string(), m, true), path.string(), ": cannot write mesh");
}

}  // namespace atlasgs
