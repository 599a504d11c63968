// Surface-reconstruction metrics (building-blocks.md §C1/C2, atlasgs-reference.md §8) on point sets:
//   Accuracy     = mean over predicted points of the distance to the nearest GT point
//   Completeness = mean over GT points of the distance to the nearest predicted point
//   Chamfer      = (Accuracy + Completeness) / 2
//   Precision    = fraction of predicted points with distance < threshold (strict, as the reference)
//   Recall       = fraction of GT points with distance < threshold
//   F-score      = 2 P R / (P + R) (0 when P + R = 0)
//   Normal consistency (when both sets have normals): NC_acc = mean |n_pred . n_gt(nn)|, NC_comp the
//   other way, NC = (NC_acc + NC_comp) / 2.
// Distances in scene units (metres); fractions in [0, 1].
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "atlasgs/scene/ply_io.h"

namespace atlasgs {

struct SurfacePoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;  // empty or one unit normal per point
  bool HasNormals() const { return !points.empty() && normals.size() == points.size(); }
};

// `count` points uniformly distributed over the surface area (triangle chosen with probability
// proportional to its area, then a uniform barycentric point), each with its face normal.
// Deterministic for a seed. Degenerate (zero-area) triangles are never chosen.
SurfacePoints SampleSurface(const TriangleMesh& mesh, size_t count, uint64_t seed);

// The mesh vertices with area-weighted vertex normals (zero-area neighbourhoods get no valid normal:
// (0, 0, 0)).
SurfacePoints MeshVertices(const TriangleMesh& mesh);

// Open3D's voxel downsampling (one averaged point per occupied voxel), normals averaged and
// renormalised.
SurfacePoints VoxelDownsample(const SurfacePoints& points, double voxel_size);

// Distance from each query to its nearest reference point (KD-tree), and that point's index.
void NearestNeighbors(const std::vector<Eigen::Vector3d>& reference, const std::vector<Eigen::Vector3d>& queries,
                      std::vector<double>* distances, std::vector<int>* indices);

struct MetricOptions {
  double threshold = 0.05;  // metres (the reference's 5 cm for every protocol)
  void Validate() const;
};

struct ReconstructionMetrics {
  double accuracy = 0, completeness = 0, chamfer = 0;
  double precision = 0, recall = 0, fscore = 0;
  bool has_normal_consistency = false;
  double nc_accuracy = 0, nc_completeness = 0, normal_consistency = 0;
  double threshold = 0;
  size_t num_pred = 0, num_gt = 0;
};

ReconstructionMetrics ComputeMetrics(const SurfacePoints& pred, const SurfacePoints& gt, const MetricOptions& options);

}  // namespace atlasgs
