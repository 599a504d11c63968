#include "atlasgs/synth/texture.h"

#include <algorithm>
#include <cmath>

#include "atlasgs/synth/noise.h"

namespace atlasgs {
namespace {

using Vec3 = Eigen::Vector3d;
using synth_noise::Fbm2;
using synth_noise::Hash;
using synth_noise::Unit;
using synth_noise::ValueNoise2;

double Smooth(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Wood planks of width `scale` along v, ~8x longer along u, staggered; per-plank tone, grain, seams.
Vec3 Planks(const Material& m, double u, double v) {
  const double w = m.scale, len = 8 * m.scale;
  const double row = std::floor(v / w);
  const double uu = u + Unit(Hash(m.seed, static_cast<uint64_t>(static_cast<int64_t>(row)))) * len;
  const double col = std::floor(uu / len);
  const uint64_t plank = Hash(m.seed, static_cast<uint64_t>(static_cast<int64_t>(row)), static_cast<uint64_t>(static_cast<int64_t>(col)));
  const double tone = Unit(plank);
  const double grain = 0.5 + 0.5 * std::sin(2 * 3.14159265 * (v / w * 6 + 1.5 * Fbm2(uu * 1.5, v * 6, plank, 3)));
  const double fine = Fbm2(uu * 40, v * 160, m.seed + 1, 3);
  double t = 0.25 + 0.5 * tone + 0.25 * grain + 0.15 * fine;
  Vec3 c = m.color_b + std::clamp(t, 0.0, 1.0) * (m.color_a - m.color_b);
  const double fv = v / w - row, fu = uu / len - col;
  const double seam = std::min(Smooth(0.0, 0.03, fv) * Smooth(0.0, 0.03, 1 - fv),
                               Smooth(0.0, 0.004, fu) * Smooth(0.0, 0.004, 1 - fu));
  return c * (0.35 + 0.65 * seam);
}

// Square tiles of size `scale` with dark grout, per-tile shade and speckle.
Vec3 Tiles(const Material& m, double u, double v) {
  const double s = m.scale;
  const double iu = std::floor(u / s), iv = std::floor(v / s);
  const double fu = u / s - iu, fv = v / s - iv;
  const uint64_t tile = Hash(m.seed, static_cast<uint64_t>(static_cast<int64_t>(iu)), static_cast<uint64_t>(static_cast<int64_t>(iv)));
  const double g = 0.012 / s;
  const double grout = Smooth(0.0, g, fu) * Smooth(0.0, g, 1 - fu) * Smooth(0.0, g, fv) * Smooth(0.0, g, 1 - fv);
  const double speckle = Fbm2(u * 90, v * 90, m.seed + 3, 3);
  const double marble = Fbm2(u * 6, v * 6, tile, 4);
  Vec3 c = m.color_a * (0.8 + 0.2 * Unit(tile) + 0.15 * marble + 0.12 * speckle);
  return m.color_b + grout * (c - m.color_b);
}

// Woven fabric: fine weave, coarse colour blotches and a broad stripe pattern.
Vec3 Fabric(const Material& m, double u, double v) {
  const double weave = std::sin(u * 2 * 3.14159265 * 120) * std::sin(v * 2 * 3.14159265 * 120);
  const double stripes = 0.5 + 0.5 * std::sin((u + 0.3 * v) / m.scale * 3.14159265);
  const double blotch = Fbm2(u * 8, v * 8, m.seed, 4);
  const double t = std::clamp(0.5 * stripes + 0.3 * blotch + 0.15 * weave + 0.25, 0.0, 1.0);
  return m.color_b + t * (m.color_a - m.color_b);
}

// Checkerboard of period `scale` with noise inside the cells.
Vec3 Checker(const Material& m, double u, double v) {
  const int64_t i = static_cast<int64_t>(std::floor(u / m.scale)) + static_cast<int64_t>(std::floor(v / m.scale));
  const double n = Fbm2(u * 30, v * 30, m.seed, 3);
  const Vec3 base = (i & 1) ? m.color_a : m.color_b;
  return base * (0.85 + 0.25 * n);
}

// Facade: plaster with noise, a grid of windows (floors 3 m high, bays `scale` wide), window frames.
Vec3 Facade(const Material& m, double u, double v) {
  const double floor_h = 3.0, bay = m.scale;
  const double fu = u / bay - std::floor(u / bay), fv = v / floor_h - std::floor(v / floor_h);
  const double plaster_noise = 0.1 * Fbm2(u * 3, v * 3, m.seed, 3) + 0.08 * Fbm2(u * 40, v * 40, m.seed + 1, 2);
  Vec3 wall = m.color_a * (1.0 + plaster_noise);
  // Storey line.
  if (fv < 0.04) wall *= 0.75;
  const bool ground_floor = v < floor_h;
  const double wu0 = 0.25, wu1 = 0.75, wv0 = ground_floor ? 0.05 : 0.3, wv1 = 0.85;
  const bool in_window = fu > wu0 && fu < wu1 && fv > wv0 && fv < wv1;
  const bool in_frame = fu > wu0 - 0.04 && fu < wu1 + 0.04 && fv > wv0 - 0.04 && fv < wv1 + 0.04;
  if (in_window) {
    const uint64_t win = Hash(m.seed, static_cast<uint64_t>(static_cast<int64_t>(std::floor(u / bay))),
                              static_cast<uint64_t>(static_cast<int64_t>(std::floor(v / floor_h))));
    const double reflect = 0.6 * (fv - wv0) / (wv1 - wv0) + 0.4 * Unit(win);
    Vec3 glass = m.color_b * (0.6 + 0.8 * reflect);
    // Mullion in the middle of each window.
    if (std::abs(fu - 0.5) < 0.015) glass = Vec3(0.8, 0.8, 0.78);
    return glass;
  }
  if (in_frame) return Vec3(0.85, 0.84, 0.8);
  return wall;
}

// Asphalt: grey with fine grain and a few lane markings along u.
Vec3 Asphalt(const Material& m, double u, double v) {
  const double grain = 0.18 * Fbm2(u * 25, v * 25, m.seed, 4) + 0.1 * Fbm2(u * 150, v * 150, m.seed + 1, 2);
  const double patches = 0.15 * Fbm2(u * 0.3, v * 0.3, m.seed + 2, 3);
  Vec3 c = m.color_a * (1.0 + grain + patches);
  // Dashed markings every 12 m, 0.15 m wide, dashes 3 m long.
  const double fv = v / 12.0 - std::floor(v / 12.0), fu = u / 6.0 - std::floor(u / 6.0);
  if (std::abs(fv - 0.5) * 12.0 < 0.075 && fu < 0.5) c = Vec3(0.85, 0.85, 0.8);
  return c;
}

// A framed print: a dark frame, a light mat, and a picture of soft colour fields with fine detail.
Vec3 PosterAlbedo(const Poster& p, double u, double v) {
  const double edge = std::min(std::min(u - p.u0, p.u1 - u), std::min(v - p.v0, p.v1 - v));
  if (edge < 0.015) return Vec3(0.06, 0.05, 0.05);
  if (edge < 0.055) return Vec3(0.82, 0.81, 0.78);
  const double a = 0.5 + 0.5 * Fbm2(u * 5, v * 5, p.seed, 4), b = 0.5 + 0.5 * Fbm2(u * 5 + 17.3, v * 5 + 9.1, p.seed + 1, 4);
  Vec3 c = p.colors[0] + Smooth(0.3, 0.7, a) * (p.colors[1] - p.colors[0]);
  c += Smooth(0.45, 0.6, b) * (p.colors[2] - c);
  return c * (0.9 + 0.1 * Fbm2(u * 60, v * 60, p.seed + 2, 2));
}

}  // namespace

Vec3 SynthAlbedo(const SynthScene& scene, int face, const Vec3& x_local) {
  const Material& m = scene.materials[scene.face_materials[face]];
  const double u = x_local.dot(scene.face_u[face]), v = x_local.dot(scene.face_v[face]);
  switch (m.kind) {
    case MaterialKind::kPlanks: return Planks(m, u, v);
    case MaterialKind::kTiles: return Tiles(m, u, v);
    case MaterialKind::kFabric: return Fabric(m, u, v);
    case MaterialKind::kChecker: return Checker(m, u, v);
    case MaterialKind::kFacade: return Facade(m, u, v);
    case MaterialKind::kAsphalt: return Asphalt(m, u, v);
    case MaterialKind::kPlain:
    default:
      for (const Poster& p : m.posters)
        if (u >= p.u0 && u <= p.u1 && v >= p.v0 && v <= p.v1) return PosterAlbedo(p, u, v);
      // Faint paint noise only: by default ~2 % at 0.25 m and ~1 % at 2 cm.
      return m.color_a * (1.0 + m.paint_coarse * Fbm2(u * 4, v * 4, m.seed, 3) +
                          m.paint_fine * ValueNoise2(u * m.paint_fine_freq, v * m.paint_fine_freq, m.seed + 1));
  }
}

double AmbientIrradiance(const SynthScene& scene, const Vec3& n_local) {
  // Hemispherical ambient: a little brighter for up-facing surfaces.
  return scene.ambient * (0.85 + 0.15 * n_local.z());
}

double PointLightIrradiance(double intensity, const Vec3& n, const Vec3& to_light) {
  const double dist2 = to_light.squaredNorm();
  return intensity * std::max(0.0, n.dot(to_light) / std::sqrt(dist2)) / (1.0 + dist2 / 6.0);
}

double DirectionalLightIrradiance(double intensity, const Vec3& n, const Vec3& dir) {
  return intensity * std::max(0.0, n.dot(dir));
}

double SynthIrradiance(const SynthScene& scene, int face, const Vec3& x_local, const Vec3& eye_local) {
  const Eigen::Matrix3d& r = scene.world_from_local.rotation;
  Vec3 n = r.transpose() * scene.face_normals[face];
  if (n.dot(eye_local - x_local) < 0) n = -n;
  double irradiance = AmbientIrradiance(scene, n);
  for (const SynthLight& light : scene.lights)
    irradiance += light.directional ? DirectionalLightIrradiance(light.intensity, n, light.position_local)
                                    : PointLightIrradiance(light.intensity, n, light.position_local - x_local);
  return irradiance;
}

Vec3 SynthShade(const SynthScene& scene, int face, const Vec3& x_local, const Vec3& eye_local) {
  return SynthAlbedo(scene, face, x_local) * SynthIrradiance(scene, face, x_local, eye_local);
}

Vec3 MaterialMeanColor(const Material& m) {
  switch (m.kind) {
    case MaterialKind::kFacade: return 0.7 * m.color_a + 0.3 * m.color_b;
    case MaterialKind::kPlain: return m.color_a;
    default: return 0.5 * (m.color_a + m.color_b);
  }
}

uint8_t LinearToU8(double v) {
  const double s = std::pow(std::clamp(v, 0.0, 1.0), 1.0 / 2.2);
  return static_cast<uint8_t>(std::lround(255.0 * s));
}

}  // namespace atlasgs
