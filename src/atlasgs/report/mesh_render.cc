#include "atlasgs/report/mesh_render.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <open3d/core/Tensor.h>
#include <open3d/t/geometry/RaycastingScene.h>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

struct ClipVertex {
  Eigen::Vector3d p;  // camera frame
  Eigen::Vector3f c;
};

// A clipped, projected triangle: screen positions, 1/z and colour/z for perspective-correct
// interpolation, and its camera-frame unit normal for shading.
struct ScreenTriangle {
  float x[3], y[3], inv_z[3];
  Eigen::Vector3f c_over_z[3];
  Eigen::Vector3f normal;
  int face;
  float min_y, max_y;
};

// Sutherland-Hodgman against z >= near: a triangle becomes a polygon of 0, 3 or 4 vertices.
int ClipNear(const ClipVertex in[3], double near, ClipVertex out[4]) {
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const ClipVertex& a = in[i];
    const ClipVertex& b = in[(i + 1) % 3];
    const bool a_in = a.p.z() >= near, b_in = b.p.z() >= near;
    if (a_in) out[n++] = a;
    if (a_in != b_in) {
      const double t = (near - a.p.z()) / (b.p.z() - a.p.z());
      out[n++] = {a.p + t * (b.p - a.p), a.c + float(t) * (b.c - a.c)};
    }
  }
  return n;
}

}  // namespace

Eigen::Vector3d SceneUp(const Dataset& dataset) {
  if (dataset.structure) return dataset.structure->gravity_normal.normalized();
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const Frame& f : dataset.frames) up -= f.camera.cam_from_world.rotation.row(1).transpose();
  return up.norm() > 1e-9 ? up.normalized() : Eigen::Vector3d::UnitZ();
}

Eigen::Vector3d MeanViewDirection(const Dataset& dataset) {
  Eigen::Vector3d forward = Eigen::Vector3d::Zero();
  for (const Frame& f : dataset.frames) forward += f.camera.cam_from_world.rotation.row(2).transpose();
  return forward;
}

OverviewPose MeshOverview(const std::vector<Eigen::Vector3d>& vertices, const Eigen::Vector3d& up,
                          const Eigen::Vector3d& forward) {
  ATLASGS_CHECK(!vertices.empty(), "MeshOverview: no vertices");
  Eigen::Vector3d lo = vertices[0], hi = lo;
  for (const auto& v : vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  OverviewPose o;
  o.up = up.normalized();
  o.target = (lo + hi) / 2;
  o.radius = std::max(1e-3, (hi - lo).norm() / 2);
  Eigen::Vector3d h = forward - forward.dot(o.up) * o.up;
  h = h.norm() > 1e-6 ? h.normalized() : o.up.unitOrthogonal();
  const double elevation = 50.0 * M_PI / 180;
  const double dist = 0.85 * o.radius / std::sin(o.fov_rad / 2);  // a box fills less than its bounding sphere
  o.eye = o.target + dist * (std::cos(elevation) * -h + std::sin(elevation) * o.up);
  return o;
}

Eigen::Vector3f ErrorColor(double t) {
  static const float kStops[5][3] = {{0.10f, 0.10f, 0.55f}, {0.10f, 0.75f, 0.90f}, {0.20f, 0.80f, 0.25f},
                                     {0.95f, 0.85f, 0.15f}, {0.80f, 0.10f, 0.10f}};
  t = std::clamp(std::isfinite(t) ? t : 1.0, 0.0, 1.0) * 4.0;
  const int i = std::min(3, int(t));
  const float f = float(t - i);
  return {kStops[i][0] * (1 - f) + kStops[i + 1][0] * f, kStops[i][1] * (1 - f) + kStops[i + 1][1] * f,
          kStops[i][2] * (1 - f) + kStops[i + 1][2] * f};
}

MeshRender RenderMesh(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& colors, const Camera& camera,
                      const MeshRenderOptions& options) {
  const Intrinsics& k = camera.intrinsics;
  ATLASGS_CHECK(k.IsValid(), "RenderMesh: invalid camera intrinsics");
  ATLASGS_CHECK(colors.empty() || colors.size() == mesh.vertices.size(), "RenderMesh: ", colors.size(),
                " colours for ", mesh.vertices.size(), " vertices");
  ATLASGS_CHECK(options.near_plane > 0, "RenderMesh: near_plane must be > 0");
  const int w = k.width, h = k.height;
  const Eigen::Matrix3d r = camera.cam_from_world.rotation;
  const Eigen::Vector3d t = camera.cam_from_world.translation;

  // Stage 1: transform, clip and project every triangle (per-thread lists, concatenated in order).
  const int64_t num_tris = int64_t(mesh.triangles.size());
  const int threads = omp_get_max_threads();
  std::vector<std::vector<ScreenTriangle>> lists(threads);
#pragma omp parallel num_threads(threads)
  {
    std::vector<ScreenTriangle>& list = lists[omp_get_thread_num()];
#pragma omp for schedule(static)
    for (int64_t f = 0; f < num_tris; ++f) {
      const Eigen::Vector3i& tri = mesh.triangles[f];
      ClipVertex v[3];
      for (int i = 0; i < 3; ++i) {
        v[i].p = r * mesh.vertices[tri[i]] + t;
        v[i].c = colors.empty() ? options.default_color : colors[tri[i]];
      }
      Eigen::Vector3d n = (v[1].p - v[0].p).cross(v[2].p - v[0].p);
      const double len = n.norm();
      if (!(len > 0)) continue;
      n /= len;
      if (options.cull_back_faces && n.dot(v[0].p) > 0) continue;
      ClipVertex poly[4];
      const int m = ClipNear(v, options.near_plane, poly);
      for (int j = 1; j + 1 < m; ++j) {  // fan
        const ClipVertex* corner[3] = {&poly[0], &poly[j], &poly[j + 1]};
        ScreenTriangle s;
        s.face = int(f);
        s.normal = n.cast<float>();
        for (int i = 0; i < 3; ++i) {
          const Eigen::Vector3d& p = corner[i]->p;
          s.x[i] = float(k.fx * p.x() / p.z() + k.cx);
          s.y[i] = float(k.fy * p.y() / p.z() + k.cy);
          s.inv_z[i] = float(1.0 / p.z());
          s.c_over_z[i] = corner[i]->c * s.inv_z[i];
        }
        s.min_y = std::min({s.y[0], s.y[1], s.y[2]});
        s.max_y = std::max({s.y[0], s.y[1], s.y[2]});
        const float min_x = std::min({s.x[0], s.x[1], s.x[2]}), max_x = std::max({s.x[0], s.x[1], s.x[2]});
        if (s.max_y < 0 || s.min_y > h || max_x < 0 || min_x > w) continue;
        list.push_back(s);
      }
    }
  }

  // Stage 2: row bands in parallel; each band rasterises every triangle overlapping it into its
  // own rows of the z-buffer (1/z, larger = nearer), so no two threads write the same pixel.
  MeshRender out;
  out.depth.assign(size_t(w) * h, 0.0f);
  out.face.assign(size_t(w) * h, -1);
  std::vector<float> inv_depth(size_t(w) * h, 0.0f);
  std::vector<Eigen::Vector3f> color(size_t(w) * h, options.background);
  const int band = 8;
  const int num_bands = (h + band - 1) / band;
#pragma omp parallel for schedule(dynamic) num_threads(threads)
  for (int b = 0; b < num_bands; ++b) {
    const int y0 = b * band, y1 = std::min(h, y0 + band);
    for (const auto& list : lists)
      for (const ScreenTriangle& s : list) {
        if (s.max_y < y0 + 0.5f - 1 || s.min_y > y1 - 0.5f + 1) continue;
        const float area = (s.x[1] - s.x[0]) * (s.y[2] - s.y[0]) - (s.x[2] - s.x[0]) * (s.y[1] - s.y[0]);
        if (area == 0) continue;
        // Pixel rows/columns whose centres lie in the triangle's bounding box.
        const int ya = std::max(y0, int(std::ceil(s.min_y - 0.5f)));
        const int yb = std::min(y1 - 1, int(std::floor(s.max_y - 0.5f)));
        const int xa = std::max(0, int(std::ceil(std::min({s.x[0], s.x[1], s.x[2]}) - 0.5f)));
        const int xb = std::min(w - 1, int(std::floor(std::max({s.x[0], s.x[1], s.x[2]}) - 0.5f)));
        for (int y = ya; y <= yb; ++y) {
          const float py = y + 0.5f;
          for (int x = xa; x <= xb; ++x) {
            const float px = x + 0.5f;
            // Barycentrics from edge functions (either winding).
            const float w0 = ((s.x[1] - px) * (s.y[2] - py) - (s.x[2] - px) * (s.y[1] - py)) / area;
            const float w1 = ((s.x[2] - px) * (s.y[0] - py) - (s.x[0] - px) * (s.y[2] - py)) / area;
            const float w2 = 1 - w0 - w1;
            if (w0 < 0 || w1 < 0 || w2 < 0) continue;
            const float iz = w0 * s.inv_z[0] + w1 * s.inv_z[1] + w2 * s.inv_z[2];
            const size_t idx = size_t(y) * w + x;
            if (!(iz > inv_depth[idx])) continue;
            inv_depth[idx] = iz;
            out.face[idx] = s.face;
            const Eigen::Vector3f c = (w0 * s.c_over_z[0] + w1 * s.c_over_z[1] + w2 * s.c_over_z[2]) / iz;
            const Eigen::Vector3f ray =
                Eigen::Vector3f(float((px - k.cx) / k.fx), float((py - k.cy) / k.fy), 1.0f).normalized();
            const float shade = options.ambient + (1 - options.ambient) * std::abs(ray.dot(s.normal));
            color[idx] = c * shade;
          }
        }
      }
  }
  out.image.width = w;
  out.image.height = h;
  out.image.channels = 3;
  out.image.pixels.resize(size_t(w) * h * 3);
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    if (inv_depth[i] > 0) out.depth[i] = 1.0f / inv_depth[i];
    for (int c = 0; c < 3; ++c)
      out.image.pixels[3 * i + c] = uint8_t(std::lround(std::clamp(color[i][c], 0.0f, 1.0f) * 255.0f));
  }
  return out;
}

std::vector<double> DistanceToMesh(const std::vector<Eigen::Vector3d>& points, const TriangleMesh& reference) {
  namespace core = open3d::core;
  ATLASGS_CHECK(!reference.triangles.empty(), "DistanceToMesh: the reference mesh has no triangles");
  if (points.empty()) return {};
  std::vector<float> v;
  v.reserve(reference.vertices.size() * 3);
  for (const auto& p : reference.vertices) v.insert(v.end(), {float(p.x()), float(p.y()), float(p.z())});
  std::vector<uint32_t> f;
  f.reserve(reference.triangles.size() * 3);
  for (const auto& t : reference.triangles) f.insert(f.end(), {uint32_t(t[0]), uint32_t(t[1]), uint32_t(t[2])});
  std::vector<float> q;
  q.reserve(points.size() * 3);
  for (const auto& p : points) q.insert(q.end(), {float(p.x()), float(p.y()), float(p.z())});
  open3d::t::geometry::RaycastingScene scene;
  scene.AddTriangles(core::Tensor(v, {int64_t(reference.vertices.size()), 3}, core::Float32),
                     core::Tensor(f, {int64_t(reference.triangles.size()), 3}, core::UInt32));
  const core::Tensor d = scene.ComputeDistance(core::Tensor(q, {int64_t(points.size()), 3}, core::Float32))
                             .To(core::Float32).Contiguous();
  const float* dp = d.GetDataPtr<float>();
  return std::vector<double>(dp, dp + points.size());
}

}  // namespace atlasgs
