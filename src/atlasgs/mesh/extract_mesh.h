// `atlasgs mesh`: mesh extraction from a trained run (atlasgs-reference.md §7): render expected depth
// and colour at every training view, fuse with a TSDF, extract (marching cubes) and keep the largest
// connected clusters.
#pragma once

#include <filesystem>
#include <functional>

#include "atlasgs/mesh/cluster_filter.h"
#include "atlasgs/mesh/tsdf_fusion.h"

namespace atlasgs {

struct MeshExtractionOptions {
  TsdfOptions tsdf;                // reference: voxel 0.01 m, truncation 5 voxels, depth cut 10 m
  ClusterFilterOptions clusters;   // reference: 50 clusters, never < 50 triangles
  bool post_process = true;        // false: the fused mesh as is (the reference's fuse.ply)
  void Validate() const;
};

struct MeshExtractionResult {
  TriangleMesh fused;  // marching-cubes output (fuse.ply)
  TriangleMesh mesh;   // after cluster filtering (fuse_post.ply); == fused without post-processing
  ClusterFilterStats clusters;
  int iteration = 0;
  int views = 0;
  double render_seconds = 0, fuse_seconds = 0, post_seconds = 0;
};

// Called after each fused view with (done, total).
using MeshProgressCallback = std::function<void(int done, int total)>;

MeshExtractionResult ExtractMeshFromRun(const std::filesystem::path& run_dir, const MeshExtractionOptions& options,
                                        const MeshProgressCallback& progress = {});

}  // namespace atlasgs
