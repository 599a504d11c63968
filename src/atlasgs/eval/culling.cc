#include "atlasgs/eval/culling.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>
#include <utility>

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

// A camera's viewing volume up to a depth cut: inward unit normals of its four side planes (through the
// camera centre), in camera coordinates.
struct Frustum {
  Rigid3 cam_from_world;
  std::array<Eigen::Vector3d, 4> sides;
  double far = 0;

  Frustum(const Camera& camera, double depth_cut) : cam_from_world(camera.cam_from_world), far(depth_cut) {
    const Intrinsics& k = camera.intrinsics;
    sides[0] = Eigen::Vector3d(1, 0, k.cx / k.fx).normalized();                // x / z >= -cx / fx
    sides[1] = Eigen::Vector3d(-1, 0, (k.width - k.cx) / k.fx).normalized();   // x / z <= (W - cx) / fx
    sides[2] = Eigen::Vector3d(0, 1, k.cy / k.fy).normalized();
    sides[3] = Eigen::Vector3d(0, -1, (k.height - k.cy) / k.fy).normalized();
  }
  // Conservative: false only if the ball certainly misses the volume.
  bool MayTouch(const Eigen::Vector3d& centre_in_world, double radius) const {
    const Eigen::Vector3d c = cam_from_world * centre_in_world;
    if (c.z() + radius <= 0 || c.z() - radius >= far) return false;
    for (const Eigen::Vector3d& n : sides)
      if (n.dot(c) < -radius) return false;
    return true;
  }
};

// Longest-edge bisection of `mesh` until no edge exceeds max_edge, skipping (dropping) every piece whose
// bounding ball no frustum touches. Midpoints are shared between the two triangles of a split edge.
// `parents` receives the input face of each output triangle.
TriangleMesh SubdivideWhereSeen(const TriangleMesh& mesh, const std::vector<Frustum>& frusta, double max_edge,
                                std::vector<int>* parents) {
  constexpr size_t kMaxTriangles = 50'000'000;
  TriangleMesh out;
  out.vertices = mesh.vertices;
  const bool colored = mesh.vertex_colors.size() == mesh.vertices.size();
  if (colored) out.vertex_colors = mesh.vertex_colors;
  std::unordered_map<uint64_t, int> midpoints;
  auto midpoint = [&](int i, int j) {
    const uint64_t key = (uint64_t(std::min(i, j)) << 32) | uint32_t(std::max(i, j));
    auto [it, inserted] = midpoints.try_emplace(key, int(out.vertices.size()));
    if (inserted) {
      out.vertices.push_back(0.5 * (out.vertices[i] + out.vertices[j]));
      if (colored) out.vertex_colors.push_back(0.5 * (out.vertex_colors[i] + out.vertex_colors[j]));
    }
    return it->second;
  };
  // (triangle, input face), the first face on top.
  std::vector<std::pair<Eigen::Vector3i, int>> stack;
  stack.reserve(mesh.triangles.size());
  for (size_t f = mesh.triangles.size(); f-- > 0;) stack.emplace_back(mesh.triangles[f], int(f));
  parents->clear();
  const double max2 = max_edge * max_edge;
  while (!stack.empty()) {
    const auto [t, parent] = stack.back();
    stack.pop_back();
    const Eigen::Vector3d& a = out.vertices[t[0]];
    const Eigen::Vector3d& b = out.vertices[t[1]];
    const Eigen::Vector3d& c = out.vertices[t[2]];
    const Eigen::Vector3d centre = (a + b + c) / 3;
    const double radius = std::sqrt(std::max({(a - centre).squaredNorm(), (b - centre).squaredNorm(),
                                              (c - centre).squaredNorm()}));
    bool touched = false;
    for (const Frustum& f : frusta)
      if ((touched = f.MayTouch(centre, radius))) break;
    if (!touched) continue;
    const std::array<double, 3> len2 = {(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()};
    const int e = int(std::max_element(len2.begin(), len2.end()) - len2.begin());
    if (len2[e] <= max2) {
      out.triangles.push_back(t);
      parents->push_back(parent);
      ATLASGS_CHECK(out.triangles.size() <= kMaxTriangles, "visibility culling: more than ", kMaxTriangles,
                    " triangles of at most ", max_edge, " m; use a larger maximum edge");
      continue;
    }
    // Edge e runs from corner e to corner e+1; the opposite corner keeps the winding.
    const int i = t[e], j = t[(e + 1) % 3], k = t[(e + 2) % 3];
    const int m = midpoint(i, j);
    stack.emplace_back(Eigen::Vector3i(i, m, k), parent);
    stack.emplace_back(Eigen::Vector3i(m, j, k), parent);
  }
  return out;
}

}  // namespace

void VisibilityOptions::Validate() const {
  ATLASGS_CHECK(depth_cut > 0, "visibility culling: depth cut must be > 0, got ", depth_cut);
  ATLASGS_CHECK(max_edge > 0, "visibility culling: maximum edge must be > 0, got ", max_edge);
  ATLASGS_CHECK(depth_tolerance >= 0 && relative_tolerance >= 0, "visibility culling: tolerances must be >= 0");
}

TriangleMesh CullToVisible(const TriangleMesh& mesh, const std::vector<Camera>& cameras,
                           const VisibilityOptions& options, const std::function<void(int, int)>& progress,
                           std::vector<int>* parent_faces) {
  options.Validate();
  ATLASGS_CHECK(!cameras.empty(), "visibility culling needs the scene's cameras (--scene)");
  ATLASGS_CHECK(!mesh.triangles.empty(), "visibility culling: the mesh has no triangles");
  for (const Eigen::Vector3d& v : mesh.vertices)
    ATLASGS_CHECK(v.allFinite(), "visibility culling: the mesh has a non-finite vertex");
  std::vector<Frustum> frusta;
  for (const Camera& c : cameras) frusta.emplace_back(c, options.depth_cut);
  std::vector<int> parents;
  const TriangleMesh fine = SubdivideWhereSeen(mesh, frusta, options.max_edge, &parents);
  if (parent_faces) parent_faces->clear();
  if (fine.triangles.empty()) return fine;
  const MeshDepthRenderer renderer(mesh);
  std::vector<char> seen(fine.triangles.size(), 0);
  std::vector<float> depth;
  const int64_t n = int64_t(fine.triangles.size());
  for (size_t ci = 0; ci < cameras.size(); ++ci) {
    const Camera& cam = cameras[ci];
    const int w = cam.intrinsics.width, h = cam.intrinsics.height;
    renderer.Render(cam, &depth);
    // The depth map decides the clear cases: in front of (or on) the surface at the point's pixel, or
    // behind everything around it. Between the two (grazing surfaces, where depth changes by a metre
    // per pixel far away, and occluding edges), a ray to the point itself decides.
    auto sees = [&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = cam.Project(p);
      if (!(q.z() > 1e-6 && q.z() < options.depth_cut && q.x() >= 0 && q.x() < w && q.y() >= 0 && q.y() < h))
        return false;
      const double slack = options.depth_tolerance + options.relative_tolerance * q.z();
      const int px = int(q.x()), py = int(q.y());
      const float d = depth[size_t(py) * w + px];
      if (d > 0 && q.z() <= d + slack) return true;
      float around = 0;  // max depth of the 3 x 3 neighbourhood; 0 = nothing hit means "far"
      bool empty = false;
      for (int y = std::max(py - 1, 0); y <= std::min(py + 1, h - 1); ++y)
        for (int x = std::max(px - 1, 0); x <= std::min(px + 1, w - 1); ++x) {
          const float e = depth[size_t(y) * w + x];
          empty |= e <= 0;
          around = std::max(around, e);
        }
      if (!empty && q.z() > around + slack) return false;
      const double hit = renderer.DepthAt(cam, q.x(), q.y());
      return hit <= 0 || q.z() <= hit + slack;
    };
#pragma omp parallel for schedule(static)
    for (int64_t t = 0; t < n; ++t) {
      if (seen[t]) continue;
      const Eigen::Vector3i& f = fine.triangles[t];
      const Eigen::Vector3d &a = fine.vertices[f[0]], &b = fine.vertices[f[1]], &c = fine.vertices[f[2]];
      seen[t] = sees((a + b + c) / 3) || sees(a) || sees(b) || sees(c);
    }
    if (progress) progress(int(ci + 1), int(cameras.size()));
  }
  // KeepTriangles keeps the order of the triangles it keeps.
  if (parent_faces)
    for (int64_t t = 0; t < n; ++t)
      if (seen[t]) parent_faces->push_back(parents[t]);
  return KeepTriangles(fine, std::vector<bool>(seen.begin(), seen.end()));
}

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

double MeshDepthRenderer::DepthAt(const Camera& camera, double x, double y) const {
  const RayHit hit = impl_->caster.Intersect(camera.Center(), camera.RayDirectionInWorld(x, y));
  return hit.Hit() ? hit.t : 0.0;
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
