// Surface-reconstruction metrics (building-blocks.md §C1/C2, atlasgs-reference.md §8) on point sets:
//   Accuracy     = mean over predicted points of the distance to the nearest GT point
//   Completeness = mean over GT points of the distance to the nearest predicted point
//   Chamfer      = (Accuracy + Completeness) / 2
//   Precision    = fraction of predicted points with distance < threshold (strict, as the reference)
//   Recall       = fraction of GT points with distance < threshold
//   F-score      = 2 P R / (P + R) (0 when P + R = 0)
//   Normal consistency (when both sets have normals): NC_acc = mean |n_pred . n_gt(nn)|, NC_comp the
//   other way, NC = (NC_acc + NC_comp) / 2.
// Per class (when the GT points carry labels, eval/labels.h): a predicted point takes the label of its
// nearest GT point (the Accuracy query); Precision_c / Acc_c over the predicted points labelled c,
// Recall_c / Comp_c over the GT points of class c.
// Distances in scene units (metres); fractions in [0, 1].
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "atlasgs/eval/labels.h"
#include "atlasgs/scene/ply_io.h"

namespace atlasgs {

struct SurfacePoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;  // empty or one unit normal per point
  std::vector<int> labels;               // empty or one class per point (kNoLabel: none)
  bool HasNormals() const { return !points.empty() && normals.size() == points.size(); }
  bool HasLabels() const { return !points.empty() && labels.size() == points.size(); }
};

// `count` points uniformly distributed over the surface area (triangle chosen with probability
// proportional to its area, then a uniform barycentric point), each with its face normal and, in
// `face_ids` if given, the index of its triangle. Deterministic for a seed (`face_ids` changes
// nothing else). Degenerate (zero-area) triangles are never chosen.
SurfacePoints SampleSurface(const TriangleMesh& mesh, size_t count, uint64_t seed,
                            std::vector<int>* face_ids = nullptr);

// The mesh vertices with area-weighted vertex normals (zero-area neighbourhoods get no valid normal:
// (0, 0, 0)).
SurfacePoints MeshVertices(const TriangleMesh& mesh);

// Open3D's voxel downsampling (one averaged point per occupied voxel), normals averaged and
// renormalised. Labels, if any, are carried: each voxel takes the majority label of its points (the
// lowest class on ties; kNoLabel only where unlabelled points outnumber every class).
SurfacePoints VoxelDownsample(const SurfacePoints& points, double voxel_size);

// Distance from each query to its nearest reference point (KD-tree), and that point's index.
void NearestNeighbors(const std::vector<Eigen::Vector3d>& reference, const std::vector<Eigen::Vector3d>& queries,
                      std::vector<double>* distances, std::vector<int>* indices);

struct MetricOptions {
  double threshold = 0.05;  // metres (the reference's 5 cm for every protocol)
  void Validate() const;
};

// The metrics of one class; nullopt where undefined: everything for a class without GT points,
// precision and accuracy where no predicted point has the class (its F-score is then 0).
struct ClassMetrics {
  std::optional<double> precision, recall, fscore, accuracy, completeness;
  size_t num_pred = 0, num_gt = 0;
};

struct ReconstructionMetrics {
  double accuracy = 0, completeness = 0, chamfer = 0;
  double precision = 0, recall = 0, fscore = 0;
  bool has_normal_consistency = false;
  double nc_accuracy = 0, nc_completeness = 0, normal_consistency = 0;
  double threshold = 0;
  size_t num_pred = 0, num_gt = 0;
  std::vector<ClassMetrics> per_class;  // kNumSemanticClasses entries when the GT has labels, else empty
};

ReconstructionMetrics ComputeMetrics(const SurfacePoints& pred, const SurfacePoints& gt, const MetricOptions& options);

}  // namespace atlasgs
