#include "atlasgs/mesh/cluster_filter.h"

#include <open3d/geometry/TriangleMesh.h>

#include <algorithm>
#include <functional>

#include "atlasgs/mesh/open3d_mesh.h"
#include "atlasgs/util/error.h"

namespace atlasgs {

void ClusterFilterOptions::Validate() const {
  ATLASGS_CHECK(num_clusters >= 1, "num_clusters must be >= 1, got ", num_clusters);
  ATLASGS_CHECK(min_triangles >= 0, "min cluster triangles must be >= 0, got ", min_triangles);
}

TriangleMesh FilterClusters(const TriangleMesh& mesh, const ClusterFilterOptions& options, ClusterFilterStats* stats) {
  options.Validate();
  ClusterFilterStats s;
  s.vertices_before = mesh.vertices.size();
  s.triangles_before = mesh.triangles.size();
  auto m = ToOpen3D(mesh);
  if (!mesh.triangles.empty()) {
    const auto [cluster_of, cluster_size, cluster_area] = m->ClusterConnectedTriangles();
    (void)cluster_area;
    std::vector<size_t> sorted = cluster_size;
    std::sort(sorted.begin(), sorted.end(), std::greater<size_t>());
    s.clusters = sorted.size();
    // Size of the num_clusters-th largest cluster (the smallest one if there are fewer clusters).
    const size_t nth = sorted[std::min<size_t>(options.num_clusters, sorted.size()) - 1];
    s.threshold = std::max<size_t>(nth, size_t(options.min_triangles));
    std::vector<bool> remove(cluster_of.size());
    for (size_t t = 0; t < cluster_of.size(); ++t) remove[t] = cluster_size[cluster_of[t]] < s.threshold;
    for (size_t c : cluster_size) s.kept_clusters += c >= s.threshold;
    m->RemoveTrianglesByMask(remove);
    m->RemoveUnreferencedVertices();
    m->RemoveDegenerateTriangles();
  }
  TriangleMesh out = FromOpen3D(*m);
  s.vertices_after = out.vertices.size();
  s.triangles_after = out.triangles.size();
  if (stats) *stats = s;
  return out;
}

}  // namespace atlasgs
