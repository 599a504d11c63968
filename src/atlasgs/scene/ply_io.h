// PLY point clouds and triangle meshes: read by our own parser (scene/ply_reader.h: ascii and binary,
// any scalar type), written as binary little-endian PLY (double coordinates, uchar colours), durably:
// a full disk or an unwritable folder is an error naming the file, and the previous file stays.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "atlasgs/scene/dataset.h"

namespace atlasgs {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Eigen::Vector3d> vertex_colors;  // optional, [0,1]
};

PointCloud ReadPointCloudPly(const std::filesystem::path& path);
void WritePointCloudPly(const std::filesystem::path& path, const PointCloud& cloud);
TriangleMesh ReadMeshPly(const std::filesystem::path& path);
void WriteMeshPly(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace atlasgs
