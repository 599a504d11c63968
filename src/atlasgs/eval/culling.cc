#include "atlasgs/eval/culling.h"

#include <open3d/geometry/BoundingVolume.h>
#include <open3d/geometry/TriangleMesh.h>

#include "atlasgs/mesh/open3d_mesh.h"
#include "atlasgs/synth/raycaster.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

// Keeps triangles whose flag is true, drops unreferenced vertices (colours follow).
TriangleMesh KeepTriangles(const TriangleMesh& mesh, const std::vector<bool>& keep) {
  auto m = ToOpen3D(mesh);
  std::vector<bool> remove(keep.size());
  for (size_t t = 0; t < keep.size(); ++t) remove[t] = !keep[t];
  m->RemoveTrianglesByMask(remove);
  m->RemoveUnreferencedVertices();
  return FromOpen3D(*m);
}

}  // namespace

TriangleMesh CropToOrientedBox(const TriangleMesh& mesh, const TriangleMesh& gt, double scale) {
  ATLASGS_CHECK(scale > 0, "OBB crop scale must be > 0, got ", scale);
  ATLASGS_CHECK(gt.vertices.size() >= 4, "OBB crop: the GT mesh has too few vertices");
  const auto box = open3d::geometry::OrientedBoundingBox::CreateFromPoints(gt.vertices);
  const Eigen::Vector3d half = 0.5 * scale * box.extent_;
  std::vector<bool> inside(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d local = box.R_.transpose() * (mesh.vertices[i] - box.center_);
    inside[i] = (local.array().abs() <= half.array()).all();
  }
  std::vector<bool> keep(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& f = mesh.triangles[t];
    keep[t] = inside[f[0]] && inside[f[1]] && inside[f[2]];
  }
  return KeepTriangles(mesh, keep);
}

TriangleMesh FrustumCull(const TriangleMesh& mesh, const std::vector<Camera>& cameras, double min_depth) {
  ATLASGS_CHECK(!cameras.empty(), "frustum culling needs at least one camera");
  std::vector<char> seen(mesh.vertices.size(), 0);
  const int64_t n = int64_t(mesh.vertices.size());
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    for (const Camera& c : cameras) {
      const Eigen::Vector3d p = c.Project(mesh.vertices[i]);
      if (p.z() > min_depth && p.x() > 0 && p.x() < c.intrinsics.width && p.y() > 0 && p.y() < c.intrinsics.height) {
        seen[i] = 1;
        break;
      }
    }
  }
  std::vector<bool> keep(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& f = mesh.triangles[t];
    keep[t] = seen[f[0]] || seen[f[1]] || seen[f[2]];
  }
  return KeepTriangles(mesh, keep);
}

struct MeshDepthRenderer::Impl {
  explicit Impl(const TriangleMesh& mesh) : caster(mesh.vertices, mesh.triangles) {}
  RayCaster caster;
};

MeshDepthRenderer::MeshDepthRenderer(const TriangleMesh& mesh) {
  ATLASGS_CHECK(!mesh.triangles.empty(), "depth rendering: the mesh has no triangles");
  impl_ = new Impl(mesh);
}

MeshDepthRenderer::~MeshDepthRenderer() { delete impl_; }

void MeshDepthRenderer::Render(const Camera& camera, std::vector<float>* depth) const {
  const Intrinsics& k = camera.intrinsics;
  ATLASGS_CHECK(k.IsValid(), "depth rendering: invalid intrinsics ", k.width, "x", k.height);
  depth->assign(size_t(k.width) * k.height, 0.f);
  const Eigen::Vector3d origin = camera.Center();
  const int h = k.height, w = k.width;
#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      // Unit-z direction through the pixel centre: the hit's ray parameter is its z-depth.
      const Eigen::Vector3d dir = camera.RayDirectionInWorld(x + 0.5, y + 0.5);
      const RayHit hit = impl_->caster.Intersect(origin, dir);
      if (hit.Hit()) (*depth)[size_t(y) * w + x] = float(hit.t);
    }
  }
}

TsdfOptions RefuseTsdfOptions() {
  TsdfOptions o;
  o.voxel_size = 0.01;
  o.sdf_trunc = 0.03;
  o.depth_cut = 5.0;
  o.use_color = false;
  return o;
}

TriangleMesh RefuseCull(const TriangleMesh& mesh, const std::vector<Camera>& cameras, const TsdfOptions& options,
                        const std::function<void(int, int)>& progress) {
  ATLASGS_CHECK(!cameras.empty(), "re-fusion culling needs the scene's cameras (--scene)");
  const MeshDepthRenderer renderer(mesh);
  TsdfFusion fusion(options);
  std::vector<float> depth;
  for (size_t i = 0; i < cameras.size(); ++i) {
    renderer.Render(cameras[i], &depth);
    fusion.Integrate(cameras[i], depth.data());
    if (progress) progress(int(i + 1), int(cameras.size()));
  }
  return fusion.Extract();
}

}  // namespace atlasgs
