#include "atlasgs/mesh/open3d_mesh.h"

#include <open3d/geometry/TriangleMesh.h>

namespace atlasgs {

std::shared_ptr<open3d::geometry::TriangleMesh> ToOpen3D(const TriangleMesh& mesh) {
  auto m = std::make_shared<open3d::geometry::TriangleMesh>();
  m->vertices_ = mesh.vertices;
  m->triangles_ = mesh.triangles;
  if (mesh.vertex_colors.size() == mesh.vertices.size()) m->vertex_colors_ = mesh.vertex_colors;
  return m;
}

TriangleMesh FromOpen3D(const open3d::geometry::TriangleMesh& mesh) {
  TriangleMesh out;
  out.vertices = mesh.vertices_;
  out.triangles = mesh.triangles_;
  if (mesh.vertex_colors_.size() == mesh.vertices_.size()) out.vertex_colors = mesh.vertex_colors_;
  return out;
}

}  // namespace atlasgs
