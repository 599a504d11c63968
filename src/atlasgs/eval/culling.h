// Culling of a predicted mesh before the metrics (building-blocks.md §C1-C2, atlasgs-reference.md §8).
#pragma once

#include <functional>
#include <vector>

#include "atlasgs/mesh/tsdf_fusion.h"
#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/ply_io.h"

namespace atlasgs {

// Replica: crop `mesh` to the oriented bounding box of `gt`'s vertices with its extents scaled by
// `scale` about the box centre (the reference scales min/max of the centred OBB frame by 1.05). A
// triangle is kept only if all three vertices are inside; unreferenced vertices are removed.
// The OBB is Open3D's (PCA-based); trimesh's oriented_bounds is a minimum-volume box, which for a
// room differs little, and the PCA box is never smaller than the GT it bounds.
TriangleMesh CropToOrientedBox(const TriangleMesh& mesh, const TriangleMesh& gt, double scale = 1.05);

// Frustum culling (NICE-SLAM / MonoSDF cull_mesh.py): a vertex is seen by a camera if its depth is
// > min_depth and it projects strictly inside (0, W) x (0, H); no occlusion test. A triangle is removed
// only if none of its vertices is seen by any camera.
TriangleMesh FrustumCull(const TriangleMesh& mesh, const std::vector<Camera>& cameras, double min_depth = 1e-5);

// Ray-cast z-depth of `mesh` at every pixel centre of `camera` (0 = nothing hit), row-major H x W.
// Both faces of a triangle are hit (as pyrender's double-sided default for culling).
class MeshDepthRenderer {
 public:
  explicit MeshDepthRenderer(const TriangleMesh& mesh);
  ~MeshDepthRenderer();
  void Render(const Camera& camera, std::vector<float>* depth) const;
  // z-depth of the first hit along the ray through image point (x, y) (pixel units, pixel centres at
  // +0.5); 0 if nothing is hit. Thread-safe.
  double DepthAt(const Camera& camera, double x, double y) const;

 private:
  struct Impl;
  Impl* impl_;
};

// The re-fusion culling of the ScanNet / ScanNet++ protocols: render the mesh's depth at every camera
// (each at its own intrinsics and size) and fuse those depths into a new TSDF mesh, which keeps only
// what the cameras observe. Defaults of the reference: voxel 0.01 m, truncation 0.03 m, depth cut 5 m.
TsdfOptions RefuseTsdfOptions();
TriangleMesh RefuseCull(const TriangleMesh& mesh, const std::vector<Camera>& cameras, const TsdfOptions& options,
                        const std::function<void(int done, int total)>& progress = {});

// Visibility culling of a GT mesh (not in the reference; docs/evaluation.md "street"): keeps the part of
// `mesh` that at least one camera sees, unoccluded (by `mesh` itself) and nearer than `depth_cut`, which
// should be the prediction's fusion depth cut. A GT whose surfaces no camera could have seen would
// otherwise count against completeness and recall (on the synth street the ground plane spans ~200 m
// around cameras that fuse up to 10 m). Triangles are bisected along their longest edge until no edge
// exceeds `max_edge` (only where some camera frustum reaches), so the crop follows the visible region to
// within about that length. A triangle is kept when its centroid or one of its corners is seen.
// `parent_faces`, if given, receives for each output triangle the index of the input face it was cut
// from (to carry per-face data such as labels through the cut).
struct VisibilityOptions {
  double depth_cut = 10.0;             // metres of z-depth (atlasgs mesh's default, the reference's depth_trunc)
  double max_edge = 0.1;               // metres
  double depth_tolerance = 0.02;       // occlusion slack: a point at z is seen where the mesh renders >= z - slack
  double relative_tolerance = 0.01;    //   with slack = depth_tolerance + relative_tolerance * z
  void Validate() const;
};
TriangleMesh CullToVisible(const TriangleMesh& mesh, const std::vector<Camera>& cameras,
                           const VisibilityOptions& options,
                           const std::function<void(int done, int total)>& progress = {},
                           std::vector<int>* parent_faces = nullptr);

}  // namespace atlasgs
