#include "atlasgs/mesh/cluster_filter.h"

#include <gtest/gtest.h>

namespace atlasgs {
namespace {

// k separate strips of n_k triangles each (a strip: a row of quads, 2 triangles per quad).
TriangleMesh Strips(const std::vector<int>& quads) {
  TriangleMesh m;
  for (size_t s = 0; s < quads.size(); ++s) {
    const int base = int(m.vertices.size());
    for (int i = 0; i <= quads[s]; ++i) {
      m.vertices.emplace_back(i, 10.0 * s, 0);
      m.vertices.emplace_back(i, 10.0 * s + 1, 0);
    }
    for (int i = 0; i < quads[s]; ++i) {
      const int a = base + 2 * i;
      m.triangles.emplace_back(a, a + 2, a + 3);
      m.triangles.emplace_back(a, a + 3, a + 1);
    }
  }
  return m;
}

TEST(ClusterFilter, KeepsLargestClustersAboveMinimum) {
  // Clusters of 200, 100, 60, 40 and 10 triangles.
  const TriangleMesh m = Strips({100, 50, 30, 20, 5});
  ClusterFilterOptions o;
  o.num_clusters = 2;
  ClusterFilterStats s;
  const TriangleMesh out = FilterClusters(m, o, &s);
  EXPECT_EQ(s.clusters, 5u);
  EXPECT_EQ(s.threshold, 100u);
  EXPECT_EQ(s.kept_clusters, 2u);
  EXPECT_EQ(out.triangles.size(), 300u);
  EXPECT_EQ(out.vertices.size(), 2u * 101 + 2u * 51);
}

// The reference raises IndexError with fewer clusters than num_clusters; here every cluster with at
// least min_triangles triangles stays.
TEST(ClusterFilter, FewerClustersThanRequested) {
  const TriangleMesh m = Strips({100, 50, 30, 20, 5});
  ClusterFilterStats s;
  const TriangleMesh out = FilterClusters(m, ClusterFilterOptions{}, &s);  // 50 clusters, >= 50 triangles
  EXPECT_EQ(s.threshold, 50u);
  EXPECT_EQ(s.kept_clusters, 3u);
  EXPECT_EQ(out.triangles.size(), 360u);
  ClusterFilterOptions none;
  none.min_triangles = 0;
  EXPECT_EQ(FilterClusters(m, none).triangles.size(), 410u);
}

TEST(ClusterFilter, RejectsBadOptions) {
  ClusterFilterOptions o;
  o.num_clusters = 0;
  EXPECT_THROW(FilterClusters(Strips({3}), o), std::exception);
}

}  // namespace
}  // namespace atlasgs
