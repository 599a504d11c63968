#include "atlasgs/synth/geometry.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

// Accumulates planar patches in the local frame.
class MeshBuilder {
 public:
  explicit MeshBuilder(SynthScene* scene) : scene_(scene) {}

  // Convex planar polygon (fan), wound so that its normal has a positive dot with `facing`.
  void AddPolygon(std::vector<Vec3> pts, const Vec3& facing, uint8_t label, int material, int part,
                  const Vec3& u_axis, const Vec3& v_axis) {
    Vec3 n = (pts[1] - pts[0]).cross(pts[2] - pts[0]);
    if (n.dot(facing) < 0) std::reverse(pts.begin(), pts.end());
    n = (pts[1] - pts[0]).cross(pts[2] - pts[0]).normalized();
    const int base = static_cast<int>(scene_->vertices.size());
    for (const Vec3& p : pts) scene_->vertices.push_back(p);
    for (size_t i = 1; i + 1 < pts.size(); ++i) {
      scene_->triangles.emplace_back(base, base + static_cast<int>(i), base + static_cast<int>(i) + 1);
      scene_->face_normals.push_back(n);
      scene_->face_labels.push_back(label);
      scene_->face_materials.push_back(material);
      scene_->face_parts.push_back(part);
      scene_->face_u.push_back(u_axis);
      scene_->face_v.push_back(v_axis);
    }
  }

  // Box with footprint centred at `c` (half sizes hx along axis a = (cos yaw, sin yaw), hy along the
  // perpendicular), from z0 to z1, normals outwards. The bottom is omitted when it rests on the floor.
  void AddBox(const Vec2& c, double hx, double hy, double yaw, double z0, double z1, uint8_t side_label,
              uint8_t top_label, int material, int top_material, int part) {
    const Vec2 a(std::cos(yaw), std::sin(yaw)), b(-std::sin(yaw), std::cos(yaw));
    const Vec2 corners[4] = {c - hx * a - hy * b, c + hx * a - hy * b, c + hx * a + hy * b, c - hx * a + hy * b};
    const Vec3 centre(c.x(), c.y(), 0.5 * (z0 + z1));
    const Vec3 up(0, 0, 1);
    for (int i = 0; i < 4; ++i) {
      const Vec2& p = corners[i];
      const Vec2& q = corners[(i + 1) % 4];
      std::vector<Vec3> quad = {{p.x(), p.y(), z0}, {q.x(), q.y(), z0}, {q.x(), q.y(), z1}, {p.x(), p.y(), z1}};
      const Vec3 mid = 0.25 * (quad[0] + quad[1] + quad[2] + quad[3]);
      const Vec2 e = (q - p).normalized();
      AddPolygon(quad, mid - centre, side_label, material, part, Vec3(e.x(), e.y(), 0), up);
    }
    std::vector<Vec3> top, bottom;
    for (const Vec2& p : corners) {
      top.emplace_back(p.x(), p.y(), z1);
      bottom.emplace_back(p.x(), p.y(), z0);
    }
    const Vec3 ua(a.x(), a.y(), 0), vb(b.x(), b.y(), 0);
    AddPolygon(top, up, top_label, top_material, part, ua, vb);
    if (z0 > 1e-9) AddPolygon(bottom, -up, side_label, material, part, ua, vb);
    scene_->solids.push_back({c, hx, hy, yaw, z0, z1});
  }

 private:
  SynthScene* scene_;
};

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
int UniformInt(std::mt19937_64& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }

Vec3 RandomColor(std::mt19937_64& rng, double lo, double hi) {
  return Vec3(Uniform(rng, lo, hi), Uniform(rng, lo, hi), Uniform(rng, lo, hi));
}

int AddMaterial(SynthScene* scene, MaterialKind kind, const Vec3& a, const Vec3& b, double scale,
                std::mt19937_64& rng) {
  scene->materials.push_back({kind, a, b, scale, rng()});
  return static_cast<int>(scene->materials.size()) - 1;
}

// An oriented rectangle footprint (for overlap tests).
struct Footprint {
  Vec2 c;
  double hx, hy, yaw;
  std::vector<Vec2> Corners(double pad = 0) const {
    const Vec2 a(std::cos(yaw), std::sin(yaw)), b(-std::sin(yaw), std::cos(yaw));
    const double x = hx + pad, y = hy + pad;
    return {c - x * a - y * b, c + x * a - y * b, c + x * a + y * b, c - x * a + y * b};
  }
};

// Separating-axis test of two convex polygons.
bool ConvexOverlap(const std::vector<Vec2>& p, const std::vector<Vec2>& q) {
  for (const auto* poly : {&p, &q}) {
    for (size_t i = 0; i < poly->size(); ++i) {
      const Vec2 e = (*poly)[(i + 1) % poly->size()] - (*poly)[i];
      const Vec2 axis(-e.y(), e.x());
      double pmin = 1e30, pmax = -1e30, qmin = 1e30, qmax = -1e30;
      for (const Vec2& v : p) pmin = std::min(pmin, v.dot(axis)), pmax = std::max(pmax, v.dot(axis));
      for (const Vec2& v : q) qmin = std::min(qmin, v.dot(axis)), qmax = std::max(qmax, v.dot(axis));
      if (pmax < qmin || qmax < pmin) return false;
    }
  }
  return true;
}

// Signed distance of a point inside a CCW convex polygon to its boundary (negative outside).
double InsideDistance(const std::vector<Vec2>& poly, const Vec2& x) {
  double d = 1e30;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2 p = poly[i], q = poly[(i + 1) % poly.size()];
    const Vec2 e = (q - p).normalized();
    const Vec2 inward(-e.y(), e.x());
    d = std::min(d, (x - p).dot(inward));
  }
  return d;
}

bool IsConvexCcw(const std::vector<Vec2>& poly) {
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2 a = poly[i], b = poly[(i + 1) % poly.size()], c = poly[(i + 2) % poly.size()];
    const Vec2 e1 = b - a, e2 = c - b;
    if (e1.x() * e2.y() - e1.y() * e2.x() <= 1e-6) return false;
  }
  return true;
}

// Moves the whole scene by a random rigid transform (or identity) and fills the world structure.
void PlaceInWorld(SynthScene* scene, std::mt19937_64& rng, bool tilt) {
  Rigid3 t;
  if (tilt) {
    std::normal_distribution<double> g(0, 1);
    Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
    q.normalize();
    t.rotation = q.toRotationMatrix();
    t.translation = Vec3(Uniform(rng, -3, 3), Uniform(rng, -3, 3), Uniform(rng, -3, 3));
  }
  scene->world_from_local = t;
  for (Vec3& v : scene->vertices) v = t * v;
  for (Vec3& n : scene->face_normals) n = (t.rotation * n).normalized();
  scene->up_in_world = t.rotation.col(2);
  const double n_dot_t = scene->up_in_world.dot(t.translation);
  scene->floor_offset = n_dot_t;
  scene->ceiling_offset = scene->has_ceiling ? scene->ceiling_height + n_dot_t : 0.0;
}

}  // namespace

Vec3 SolidBox::ToBoxFrame(const Vec3& p) const {
  const Vec2 d = p.head<2>() - c;
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  return Vec3(d.x() * cy + d.y() * sy, -d.x() * sy + d.y() * cy, p.z());
}

bool SolidBox::Contains(const Vec3& p) const {
  const Vec3 q = ToBoxFrame(p);
  return std::abs(q.x()) < hx && std::abs(q.y()) < hy && q.z() > z0 && q.z() < z1;
}

std::vector<double> PolygonInteriorAnglesDeg(const std::vector<Vec2>& polygon) {
  std::vector<double> out;
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) {
    const Vec2 a = polygon[(i + n - 1) % n] - polygon[i], b = polygon[(i + 1) % n] - polygon[i];
    out.push_back(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / kPi);
  }
  return out;
}

SynthScene BuildRoomScene(uint64_t seed, bool tilt_gravity) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 1);
  SynthScene scene;
  scene.type = SynthSceneType::kRoom;
  scene.has_ceiling = true;
  scene.ceiling_height = Uniform(rng, 2.6, 2.8);

  // Floor plan: 6 vertices near an ellipse (~5.2 x 4.2 m), convex, corners far from 90 degrees.
  std::vector<Vec2> poly;
  for (int attempt = 0;; ++attempt) {
    ATLASGS_CHECK(attempt < 1000, "synth: could not draw a room floor plan");
    poly.clear();
    const double phase = Uniform(rng, 0, 2 * kPi);
    for (int k = 0; k < 6; ++k) {
      const double theta = phase + 2 * kPi * k / 6 + Uniform(rng, -0.2, 0.2);
      const double r = Uniform(rng, 0.93, 1.07);
      const double x = 2.6 * r * std::cos(theta), y = 2.1 * r * std::sin(theta);
      // Rotate the ellipse by `phase` too so the plan has no preferred axis.
      poly.emplace_back(x * std::cos(phase) - y * std::sin(phase), x * std::sin(phase) + y * std::cos(phase));
    }
    if (!IsConvexCcw(poly)) continue;
    int oblique = 0;
    for (double a : PolygonInteriorAnglesDeg(poly)) oblique += std::abs(a - 90) > 15;
    if (oblique < 2) continue;
    bool short_wall = false;
    for (int k = 0; k < 6; ++k) short_wall |= (poly[(k + 1) % 6] - poly[k]).norm() < 1.2;
    if (!short_wall) break;
  }
  scene.floor_polygon = poly;
  scene.num_walls = static_cast<int>(poly.size());
  const double h = scene.ceiling_height;
  MeshBuilder mb(&scene);

  // Walls: low-texture paint, a slightly different tint per wall.
  const Vec3 paint = RandomColor(rng, 0.58, 0.7);
  for (int k = 0; k < scene.num_walls; ++k) {
    const Vec2 p = poly[k], q = poly[(k + 1) % poly.size()];
    const Vec3 tint = paint + RandomColor(rng, -0.04, 0.04);
    const int m = AddMaterial(&scene, MaterialKind::kPlain, tint, tint, 1.0, rng);
    const Vec2 e = (q - p).normalized();
    const Vec3 inward(-e.y(), e.x(), 0);
    mb.AddPolygon({{p.x(), p.y(), 0}, {q.x(), q.y(), 0}, {q.x(), q.y(), h}, {p.x(), p.y(), h}}, inward,
                  kLabelWall, m, k, Vec3(e.x(), e.y(), 0), Vec3(0, 0, 1));
  }
  // Floor: wood planks or tiles (strong high-frequency texture). Ceiling: faint noise.
  const bool planks = rng() % 2 == 0;
  const int floor_m =
      planks ? AddMaterial(&scene, MaterialKind::kPlanks, Vec3(0.55, 0.36, 0.2), Vec3(0.35, 0.2, 0.1), 0.14, rng)
             : AddMaterial(&scene, MaterialKind::kTiles, Vec3(0.75, 0.72, 0.66), Vec3(0.25, 0.24, 0.22), 0.4, rng);
  const int ceil_m = AddMaterial(&scene, MaterialKind::kPlain, Vec3(0.72, 0.72, 0.7), Vec3(0.72, 0.72, 0.7), 1.0, rng);
  std::vector<Vec3> floor_pts, ceil_pts;
  for (const Vec2& p : poly) {
    floor_pts.emplace_back(p.x(), p.y(), 0);
    ceil_pts.emplace_back(p.x(), p.y(), h);
  }
  const double floor_angle = Uniform(rng, 0, kPi);
  const Vec3 fu(std::cos(floor_angle), std::sin(floor_angle), 0), fv(-std::sin(floor_angle), std::cos(floor_angle), 0);
  mb.AddPolygon(floor_pts, Vec3(0, 0, 1), kLabelFloor, floor_m, scene.num_walls, fu, fv);
  mb.AddPolygon(ceil_pts, Vec3(0, 0, -1), kLabelCeiling, ceil_m, scene.num_walls + 1, Vec3(1, 0, 0), Vec3(0, 1, 0));

  // Furniture: wardrobes, sofas, sideboards and desks against walls (aligned with them, as in real
  // rooms), small low pieces free-standing near the centre with an arbitrary yaw; none overlapping, all
  // inside the plan. Cameras (>= 1.3 m high, >= 1 m from the walls) stay clear of all of them.
  const int num_pieces = UniformInt(rng, 5, 8);
  std::vector<Footprint> placed;
  Vec2 centroid = Vec2::Zero();
  for (const Vec2& p : poly) centroid += p / static_cast<double>(poly.size());
  int part = scene.num_walls + 2;
  int made = 0;
  for (int attempt = 0; made < num_pieces && attempt < 5000; ++attempt) {
    const int kind = made < 2 ? made : UniformInt(rng, 0, 4);  // at least one wardrobe and one sofa
    double w, d, ht;
    bool against_wall = true;
    switch (kind) {
      case 0: w = Uniform(rng, 0.8, 1.3), d = Uniform(rng, 0.45, 0.6), ht = Uniform(rng, 1.6, 2.0); break;  // wardrobe
      case 1: w = Uniform(rng, 1.5, 2.0), d = Uniform(rng, 0.75, 0.9), ht = Uniform(rng, 0.4, 0.5); break;  // sofa/bed
      case 2: w = Uniform(rng, 0.8, 1.5), d = Uniform(rng, 0.3, 0.45), ht = Uniform(rng, 0.7, 1.1); break;  // sideboard
      case 3: w = Uniform(rng, 0.9, 1.3), d = Uniform(rng, 0.55, 0.75), ht = Uniform(rng, 0.72, 0.76); break;  // desk
      default: w = Uniform(rng, 0.35, 0.6), d = Uniform(rng, 0.35, 0.5), ht = Uniform(rng, 0.4, 0.5);
               against_wall = false; break;  // stool / ottoman / coffee table, free-standing
    }
    Footprint f;
    f.hx = w / 2, f.hy = d / 2;
    if (against_wall) {
      const int k = UniformInt(rng, 0, scene.num_walls - 1);
      const Vec2 p = poly[k], q = poly[(k + 1) % poly.size()];
      const double len = (q - p).norm();
      if (len < w + 0.4) continue;
      const Vec2 e = (q - p) / len, inward(-e.y(), e.x());
      const double s = Uniform(rng, 0.2 + w / 2, len - 0.2 - w / 2);
      f.c = p + s * e + (d / 2 + 0.02) * inward;
      f.yaw = std::atan2(e.y(), e.x());
    } else {
      f.c = centroid + Vec2(Uniform(rng, -0.5, 0.5), Uniform(rng, -0.5, 0.5));
      f.yaw = Uniform(rng, 0, kPi);
    }
    bool ok = true;
    for (const Vec2& c : f.Corners()) ok &= InsideDistance(poly, c) > 0.01;
    if (!against_wall) ok &= InsideDistance(poly, f.c) > 1.0;
    for (const Footprint& g : placed) ok &= !ConvexOverlap(f.Corners(0.08), g.Corners(0.08));
    if (!ok) continue;
    placed.push_back(f);
    MaterialKind mk;
    Vec3 ca, cb;
    switch (rng() % 3) {
      case 0: mk = MaterialKind::kFabric, ca = RandomColor(rng, 0.2, 0.8), cb = RandomColor(rng, 0.1, 0.6); break;
      case 1: mk = MaterialKind::kChecker, ca = RandomColor(rng, 0.3, 0.9), cb = RandomColor(rng, 0.05, 0.4); break;
      default: mk = MaterialKind::kPlanks, ca = Vec3(0.6, 0.42, 0.25), cb = Vec3(0.3, 0.18, 0.1); break;
    }
    const int m = AddMaterial(&scene, mk, ca, cb, Uniform(rng, 0.06, 0.15), rng);
    if (kind == 3) {  // desk: top slab and four legs
      const double t = 0.04, leg = 0.025;
      mb.AddBox(f.c, f.hx, f.hy, f.yaw, ht - t, ht, kLabelOther, kLabelOther, m, m, part);
      const Vec2 a(std::cos(f.yaw), std::sin(f.yaw)), b(-std::sin(f.yaw), std::cos(f.yaw));
      for (int sx : {-1, 1})
        for (int sy : {-1, 1})
          mb.AddBox(f.c + sx * (f.hx - 0.06) * a + sy * (f.hy - 0.06) * b, leg, leg, f.yaw, 0, ht - t, kLabelOther,
                    kLabelOther, m, m, part);
    } else if (kind == 1) {  // sofa: seat plus backrest against the wall
      mb.AddBox(f.c, f.hx, f.hy, f.yaw, 0, ht, kLabelOther, kLabelOther, m, m, part);
      const Vec2 b(-std::sin(f.yaw), std::cos(f.yaw));
      mb.AddBox(f.c - (f.hy - 0.1) * b, f.hx, 0.1, f.yaw, ht, ht + 0.4, kLabelOther, kLabelOther, m, m, part);
    } else {
      mb.AddBox(f.c, f.hx, f.hy, f.yaw, 0, ht, kLabelOther, kLabelOther, m, m, part);
    }
    ++part, ++made;
  }
  ATLASGS_CHECK(made >= 5, "synth: could only place ", made, " furniture pieces");
  scene.num_pieces = made;

  // Ceiling lights halfway between the centre and three of the corners and one at the centre, plus
  // ambient fill; exposure keeps walls well below saturation so their faint noise survives.
  scene.ambient = 0.3;
  for (int k = 0; k < 6; k += 2) {
    const Vec2 p = centroid + 0.5 * (poly[k] - centroid);
    scene.lights.push_back({Vec3(p.x(), p.y(), h - 0.3), 0.3, false});
  }
  scene.lights.push_back({Vec3(centroid.x(), centroid.y(), h - 0.3), 0.25, false});
  PlaceInWorld(&scene, rng, tilt_gravity);
  return scene;
}

SynthScene BuildStreetScene(uint64_t seed, bool tilt_gravity) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 2);
  SynthScene scene;
  scene.type = SynthSceneType::kStreet;
  scene.has_ceiling = false;
  MeshBuilder mb(&scene);
  const double half = 80.0;
  const int ground_m =
      AddMaterial(&scene, MaterialKind::kAsphalt, Vec3(0.32, 0.32, 0.33), Vec3(0.18, 0.18, 0.19), 0.5, rng);
  mb.AddPolygon({{-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0}}, Vec3(0, 0, 1), kLabelFloor,
                ground_m, 0, Vec3(1, 0, 0), Vec3(0, 1, 0));
  scene.floor_polygon = {{-half, -half}, {half, -half}, {half, half}, {-half, half}};

  // Buildings around a plaza, each facing its centre. Each building stays inside its own angular
  // sector (half-angle <= 0.42 of the spacing, centres jittered by <= 0.06), so none overlap.
  const int n = UniformInt(rng, 6, 10);
  const double spacing = 2 * kPi / n, phase = Uniform(rng, 0, 2 * kPi);
  for (int k = 0; k < n; ++k) {
    const double psi = phase + k * spacing + Uniform(rng, -0.06, 0.06) * spacing;
    const double r = Uniform(rng, 16, 22), depth = Uniform(rng, 8, 14), height = Uniform(rng, 8, 24);
    const double w = 2 * r * std::tan(0.42 * spacing) * Uniform(rng, 0.75, 1.0);
    const Vec2 dir(std::cos(psi), std::sin(psi));
    const Vec2 c = (r + depth / 2) * dir;
    const Vec3 plaster = RandomColor(rng, 0.45, 0.85);
    const int facade = AddMaterial(&scene, MaterialKind::kFacade, plaster, Vec3(0.12, 0.16, 0.22) + RandomColor(rng, 0, 0.08),
                                   Uniform(rng, 2.2, 3.2), rng);
    const int roof = AddMaterial(&scene, MaterialKind::kPlain, Vec3(0.3, 0.28, 0.27), Vec3(0.3, 0.28, 0.27), 1.0, rng);
    // The box's x axis runs along the facade (perpendicular to the radial direction).
    mb.AddBox(c, w / 2, depth / 2, psi + kPi / 2, 0, height, kLabelWall, kLabelOther, facade, roof, 1 + k);
  }
  scene.num_pieces = n;
  scene.ambient = 0.4;
  const double az = Uniform(rng, 0, 2 * kPi), el = Uniform(rng, 0.7, 1.0);
  scene.lights.push_back(
      {Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)), 0.75, true});
  PlaceInWorld(&scene, rng, tilt_gravity);
  return scene;
}

SynthScene BuildScene(SynthSceneType type, uint64_t seed, bool tilt_gravity) {
  return type == SynthSceneType::kRoom ? BuildRoomScene(seed, tilt_gravity) : BuildStreetScene(seed, tilt_gravity);
}

}  // namespace atlasgs
