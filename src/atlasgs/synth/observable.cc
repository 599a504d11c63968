#include "atlasgs/synth/observable.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Tri = std::array<Vec3, 3>;

// A half-space of non-free space: n . p > offset.
struct HalfSpace {
  Vec3 n;
  double offset;
  bool Contains(const Vec3& p) const { return n.dot(p) > offset; }
};

// The scene's enclosure as half-spaces whose union is solid: below the floor, and in a room above the
// ceiling and outside each wall of the (convex) floor polygon. Their complement is convex.
std::vector<HalfSpace> Enclosure(const SynthScene& scene) {
  std::vector<HalfSpace> out = {{Vec3(0, 0, -1), 0.0}};
  if (scene.type != SynthSceneType::kRoom) return out;
  out.push_back({Vec3(0, 0, 1), scene.ceiling_height});
  const auto& poly = scene.floor_polygon;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2 e = (poly[(i + 1) % poly.size()] - poly[i]).normalized();
    const Vec3 outward(e.y(), -e.x(), 0);  // CCW polygon: the interior is on the left of each edge
    out.push_back({outward, outward.head<2>().dot(poly[i])});
  }
  return out;
}

// Conservative: false only if the triangle cannot meet the box's interior.
bool MayOverlap(const SolidBox& b, const Tri& t) {
  Vec3 lo = b.ToBoxFrame(t[0]), hi = lo;
  for (int k = 1; k < 3; ++k) {
    const Vec3 q = b.ToBoxFrame(t[k]);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  return hi.x() > -b.hx && lo.x() < b.hx && hi.y() > -b.hy && lo.y() < b.hy && hi.z() > b.z0 && lo.z() < b.z1;
}

// IsSolid with the enclosure built once.
bool SolidAt(const SynthScene& scene, const std::vector<HalfSpace>& enclosure, const Vec3& p) {
  for (const HalfSpace& h : enclosure)
    if (h.Contains(p)) return true;
  for (const SolidBox& b : scene.solids)
    if (b.Contains(p)) return true;
  return false;
}

class Splitter {
 public:
  Splitter(const SynthScene& scene, const ObservableOptions& o)
      : scene_(scene), enclosure_(Enclosure(scene)), o_(o) {}

  // Appends the observable leaves of local triangle `t` (front normal `n`) to `out`.
  void Split(const Tri& t, const Vec3& n, std::vector<Tri>* out) const {
    const Tri q = {t[0] + o_.clearance * n, t[1] + o_.clearance * n, t[2] + o_.clearance * n};
    int longest = 0;
    double edge2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double e = (t[(k + 1) % 3] - t[k]).squaredNorm();
      if (e > edge2) edge2 = e, longest = k;
    }
    if (edge2 <= o_.resolution * o_.resolution) {
      if (!SolidAt(scene_, enclosure_, (q[0] + q[1] + q[2]) / 3.0)) out->push_back(t);
      return;
    }
    switch (Classify(q)) {
      case kFree: out->push_back(t); return;
      case kSolid: return;
      case kMixed: break;
    }
    const int a = longest, b = (longest + 1) % 3, c = (longest + 2) % 3;
    const Vec3 m = 0.5 * (t[a] + t[b]);
    Split({t[a], m, t[c]}, n, out);
    Split({m, t[b], t[c]}, n, out);
  }

 private:
  enum Class { kFree, kSolid, kMixed };

  // Of the offset triangle `q`: entirely free, entirely inside one convex solid piece, or either.
  Class Classify(const Tri& q) const {
    bool any_solid = false;
    for (const HalfSpace& h : enclosure_) {
      const int in = h.Contains(q[0]) + h.Contains(q[1]) + h.Contains(q[2]);
      if (in == 3) return kSolid;
      any_solid |= in > 0;
    }
    for (const SolidBox& b : scene_.solids) {
      const int in = b.Contains(q[0]) + b.Contains(q[1]) + b.Contains(q[2]);
      if (in == 3) return kSolid;
      // With every corner outside a convex box, the triangle can still cut through it.
      any_solid |= in > 0 || MayOverlap(b, q);
    }
    // Corners all in the convex free part of the enclosure and clear of every box: all free.
    return any_solid ? kMixed : kFree;
  }

  const SynthScene& scene_;
  const std::vector<HalfSpace> enclosure_;
  const ObservableOptions& o_;
};

}  // namespace

void ObservableOptions::Validate() const {
  ATLASGS_CHECK(clearance > 0, "observable: clearance must be > 0, got ", clearance);
  ATLASGS_CHECK(resolution > 0 && resolution < 1, "observable: resolution must be in (0, 1) m, got ", resolution);
}

bool IsSolid(const SynthScene& scene, const Vec3& p) { return SolidAt(scene, Enclosure(scene), p); }

SynthScene ObservableSurface(const SynthScene& scene, const ObservableOptions& options) {
  options.Validate();
  SynthScene out = scene;
  out.vertices.clear();
  out.triangles.clear();
  out.face_normals.clear();
  out.face_labels.clear();
  out.face_materials.clear();
  out.face_parts.clear();
  out.face_u.clear();
  out.face_v.clear();
  const Splitter splitter(scene, options);
  const Rigid3 local_from_world = scene.world_from_local.Inverse();
  std::vector<Tri> leaves;
  for (int f = 0; f < scene.NumFaces(); ++f) {
    Tri t;
    for (int k = 0; k < 3; ++k) t[k] = local_from_world * scene.vertices[scene.triangles[f][k]];
    leaves.clear();
    splitter.Split(t, local_from_world.rotation * scene.face_normals[f], &leaves);
    for (const Tri& leaf : leaves) {
      const int base = static_cast<int>(out.vertices.size());
      for (const Vec3& p : leaf) out.vertices.push_back(scene.world_from_local * p);
      out.triangles.emplace_back(base, base + 1, base + 2);
      out.face_normals.push_back(scene.face_normals[f]);
      out.face_labels.push_back(scene.face_labels[f]);
      out.face_materials.push_back(scene.face_materials[f]);
      out.face_parts.push_back(scene.face_parts[f]);
      out.face_u.push_back(scene.face_u[f]);
      out.face_v.push_back(scene.face_v[f]);
    }
  }
  return out;
}

double SurfaceArea(const SynthScene& scene) {
  double a = 0;
  for (const Eigen::Vector3i& t : scene.triangles)
    a += 0.5 * (scene.vertices[t[1]] - scene.vertices[t[0]]).cross(scene.vertices[t[2]] - scene.vertices[t[0]]).norm();
  return a;
}

}  // namespace atlasgs
