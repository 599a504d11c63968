// Evaluation protocols as data (atlasgs-reference.md §8, building-blocks.md §C; docs/evaluation.md):
//   replica     crop the prediction to the GT oriented bounding box x 1.05; 200 000 surface samples on
//               each mesh; normal consistency from the samples' face normals
//   scannet     re-fusion culling of the prediction from the scene's poses at the scene's own
//               intrinsics (voxel 0.01, trunc 0.03, depth cut 5.0); mesh vertices of both meshes,
//   scannetpp   voxel-downsampled at 0.02 (ScanNet++ is the same with the H/W swap fixed)
//   matrixcity  mesh vertices downsampled at 0.02, no culling
//   street      (ours, for synthetic or GT meshes far larger than what the cameras see) the GT is cut to
//               what the scene's cameras see within the fusion depth cut (CullToVisible); no culling of
//               the prediction; 200 000 surface samples each; normal consistency as replica
// All with threshold 0.05. For the vertex protocols, normal consistency (not in the reference) uses
// area-weighted vertex normals averaged by the downsampling.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "atlasgs/eval/culling.h"
#include "atlasgs/eval/mesh_metrics.h"
#include "atlasgs/mesh/tsdf_fusion.h"
#include "atlasgs/scene/camera.h"

namespace atlasgs {

struct ProtocolSpec {
  std::string name;
  double obb_crop_scale = 0;     // > 0: crop the prediction to the GT OBB with extents x this
  bool frustum_cull = false;     // MonoSDF's cull_mesh.py step (off in every protocol; --frustum-cull)
  bool refuse_cull = false;      // re-fusion culling from the scene's cameras
  bool gt_visible_cull = false;  // cut the GT to what the scene's cameras see (street; --visible-gt)
  VisibilityOptions visibility;  // its settings
  TsdfOptions refuse;            // its TSDF (RefuseTsdfOptions())
  size_t surface_samples = 0;    // > 0: sample this many points on each surface; 0: mesh vertices
  double downsample_voxel = 0;   // > 0: voxel-downsample both point sets
  MetricOptions metrics;         // threshold
  uint64_t seed = 0;             // surface sampling (prediction uses seed, GT seed + 1)

  void Validate() const;
};

// "replica" | "scannet" | "scannetpp" | "matrixcity" | "street"; throws for anything else.
ProtocolSpec GetProtocol(const std::string& name);
std::vector<std::string> ProtocolNames();

struct EvalReport {
  ProtocolSpec protocol;
  ReconstructionMetrics metrics;
  size_t pred_vertices = 0, pred_triangles = 0;                // input prediction
  size_t culled_vertices = 0, culled_triangles = 0;            // prediction after culling
  size_t gt_vertices = 0, gt_triangles = 0;
  size_t gt_visible_triangles = 0;                             // GT after visibility culling (if on)
  int cull_cameras = 0;
  double seconds = 0;
};

// `cameras` are used only by frustum and re-fusion culling (required then). `progress` reports culling views.
// `gt_face_labels` (one class per GT face, eval/labels.h; empty: none) adds the per-class metrics: they
// follow the GT through every step (the visibility cut's pieces keep their face's label, samples their
// face's, vertices VertexLabels', the downsampling the majority of a voxel). The totals do not depend
// on them.
EvalReport EvaluateMesh(const TriangleMesh& pred, const TriangleMesh& gt, const ProtocolSpec& protocol,
                        const std::vector<Camera>& cameras = {},
                        const std::function<void(int done, int total)>& progress = {},
                        const std::vector<int>& gt_face_labels = {});

// metrics.json content (metres and fractions; "per_class" when the GT had labels, n/a as null) and the
// human table (cm and %; a second, per-class table when the GT had labels).
nlohmann::json ToJson(const EvalReport& report);
std::string FormatTable(const EvalReport& report);

}  // namespace atlasgs
