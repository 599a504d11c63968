#include "atlasgs/scene/ply_io.h"

#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/PointCloudIO.h>
#include <open3d/io/TriangleMeshIO.h>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace fs = std::filesystem;

PointCloud ReadPointCloudPly(const fs::path& path) {
  ATLASGS_CHECK(fs::exists(path), path.string(), ": file not found");
  open3d::geometry::PointCloud pc;
  ATLASGS_CHECK(open3d::io::ReadPointCloud(path.string(), pc, {"ply", false, false, false}), path.string(),
                ": cannot read point cloud PLY");
  ATLASGS_CHECK(!pc.points_.empty(), path.string(), ": point cloud has no points");
  PointCloud out;
  out.xyz = pc.points_;
  for (size_t i = 0; i < pc.points_.size(); ++i)
    out.rgb.push_back(pc.HasColors() ? Eigen::Vector3f(pc.colors_[i].cast<float>()) : Eigen::Vector3f(0.5f, 0.5f, 0.5f));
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
  open3d::geometry::TriangleMesh m;
  ATLASGS_CHECK(open3d::io::ReadTriangleMesh(path.string(), m), path.string(), ": cannot read mesh");
  ATLASGS_CHECK(!m.triangles_.empty(), path.string(), ": mesh has no triangles");
  return {m.vertices_, m.triangles_, m.vertex_colors_};
}

void WriteMeshPly(const fs::path& path, const TriangleMesh& mesh) {
  open3d::geometry::TriangleMesh m;
  m.vertices_ = mesh.vertices;
  m.triangles_ = mesh.triangles;
  m.vertex_colors_ = mesh.vertex_colors;
  ATLASGS_CHECK(open3d::io::WriteTriangleMesh(path.string(), m, true), path.string(), ": cannot write mesh");
}

}  // namespace atlasgs
