// PLY point clouds and triangle meshes (via Open3D).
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
