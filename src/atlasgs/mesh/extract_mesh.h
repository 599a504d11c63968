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
  // ExtractMeshFromRun: the TSDF voxel is the run's anchor voxel (anchor.voxel_size, also for a 2dgs
  // run, whose options carry one), as the reference fuses at the model's voxel_size (0.01 m in its
  // configs; 0.02 m in the fast preset). The truncation stays `truncation_voxels` voxels unless
  // `sdf_trunc` is set. The CLI's default; off, `tsdf.voxel_size` is used as given.
  bool voxel_from_run = false;
  ClusterFilterOptions clusters;   // reference: 50 clusters, never < 50 triangles
  bool post_process = true;        // false: the fused mesh as is (the reference's fuse.ply)
  // ExtractMeshFromRun: pixels whose rendered opacity is below this are not fused (0: every pixel, as
  // the reference). The fusion takes each pixel's expected depth, sum w z / alpha, for an opaque
  // surface; where a few faint surfels float in front of the sky that quotient puts a surface where
  // almost nothing was rendered, and their clusters survive the filter (the realistic street: Acc
  // 15.8 -> 2.9 cm). 0.05-0.3 gave the same meshes; 0.5 cuts into half-transparent ground.
  double min_alpha = 0.2;
  void Validate() const;
};

struct MeshExtractionResult {
  TriangleMesh fused;  // marching-cubes output (fuse.ply)
  TriangleMesh mesh;   // after cluster filtering (fuse_post.ply); == fused without post-processing
  ClusterFilterStats clusters;
  int iteration = 0;
  int views = 0;
  int64_t pixels_fused = 0, pixels_below_min_alpha = 0;  // ExtractMeshFromRun, over every view
  TsdfOptions tsdf;  // as used (the voxel resolved from the run)
  double render_seconds = 0, fuse_seconds = 0, post_seconds = 0;
};

// Called after each fused view with (done, total).
using MeshProgressCallback = std::function<void(int done, int total)>;

MeshExtractionResult ExtractMeshFromRun(const std::filesystem::path& run_dir, const MeshExtractionOptions& options,
                                        const MeshProgressCallback& progress = {});

// Fuses given depth maps, <depth_dir>/<frame stem>.npy (z in scene units, [H, W] at the frame's
// intrinsics, 0 = no depth), at the training views of a dataset (every llffhold-th view held out
// when `eval`), with the same fusion and post-processing. With the GT depth of a synth scene this is
// the best mesh those views and this fusion can give: an upper bound for a protocol's numbers.
MeshExtractionResult ExtractMeshFromDepthMaps(const std::filesystem::path& scene, const std::filesystem::path& depth_dir,
                                              bool eval, int llffhold, const MeshExtractionOptions& options,
                                              const MeshProgressCallback& progress = {});

}  // namespace atlasgs
