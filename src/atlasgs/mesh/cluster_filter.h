// The reference's mesh post-processing (post_process_mesh): keep the num_clusters largest connected
// triangle clusters, never a cluster under min_triangles, then drop unreferenced vertices and
// degenerate triangles. Unlike the reference (np.sort(...)[-num_clusters] raises IndexError), fewer
// clusters than num_clusters is fine: then every cluster with >= min_triangles is kept.
#pragma once

#include <cstddef>

#include "atlasgs/scene/ply_io.h"

namespace atlasgs {

struct ClusterFilterOptions {
  int num_clusters = 50;   // the reference's --num_cluster
  int min_triangles = 50;  // clusters smaller than this are always removed
  void Validate() const;
};

struct ClusterFilterStats {
  size_t clusters = 0, kept_clusters = 0;
  size_t threshold = 0;  // clusters with fewer triangles were removed
  size_t vertices_before = 0, triangles_before = 0, vertices_after = 0, triangles_after = 0;
};

TriangleMesh FilterClusters(const TriangleMesh& mesh, const ClusterFilterOptions& options,
                            ClusterFilterStats* stats = nullptr);

}  // namespace atlasgs
