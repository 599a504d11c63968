#include "atlasgs/synth/low_texture.h"

#include <algorithm>
#include <numeric>
#include <random>

#include "atlasgs/synth/noise.h"

namespace atlasgs {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// True when the wall rectangle (along-wall offsets s0..s1 from p, heights z0..z1) has no solid within
// 5 cm in front of it, checked on a 6 x 6 grid of points.
bool WallRectIsFree(const SynthScene& scene, const Vec2& p, const Vec2& e, double s0, double s1, double z0,
                    double z1) {
  const Vec2 inward(-e.y(), e.x());
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) {
      const Vec2 xy = p + (s0 + (s1 - s0) * i / 5.0) * e + 0.05 * inward;
      const Vec3 x(xy.x(), xy.y(), z0 + (z1 - z0) * j / 5.0);
      for (const SolidBox& box : scene.solids)
        if (box.Contains(x)) return false;
    }
  return true;
}

}  // namespace

void ApplyLowTexture(SynthScene* scene, uint64_t seed) {
  for (Material& m : scene->materials) {
    if (m.kind != MaterialKind::kPlain) continue;
    m.paint_coarse = kLowPaintCoarse;
    m.paint_fine = kLowPaintFine;
    m.paint_fine_freq = kLowPaintFineFreq;
  }
  if (scene->type != SynthSceneType::kRoom) return;
  std::mt19937_64 rng(synth_noise::Hash(seed, 13));
  const int wanted = 3 + static_cast<int>(rng() % 2);
  std::vector<int> walls(scene->num_walls);
  std::iota(walls.begin(), walls.end(), 0);
  std::shuffle(walls.begin(), walls.end(), rng);
  const std::vector<Vec2>& poly = scene->floor_polygon;
  int placed = 0;
  for (int k : walls) {  // at most one poster per wall, so they spread round the room
    if (placed == wanted) break;
    const Vec2 p = poly[k], q = poly[(k + 1) % poly.size()];
    const double len = (q - p).norm();
    const Vec2 e = (q - p) / len;
    const int face = static_cast<int>(std::find(scene->face_parts.begin(), scene->face_parts.end(), k) -
                                      scene->face_parts.begin());
    Material& wall = scene->materials[scene->face_materials[face]];
    for (int attempt = 0; attempt < 30; ++attempt) {
      double w = Uniform(rng, 0.5, 0.9), h = Uniform(rng, 0.6, 1.0);
      if (rng() % 3 == 0) std::swap(w, h);  // a third are landscape
      if (len < w + 0.6) continue;
      const double s = Uniform(rng, 0.3 + w / 2, len - 0.3 - w / 2);
      const double zc = std::min(Uniform(rng, 1.35, 1.65), scene->ceiling_height - 0.3 - h / 2);
      if (!WallRectIsFree(*scene, p, e, s - w / 2, s + w / 2, zc - h / 2, zc + h / 2)) continue;
      // Wall faces have u = x . e and v = z (geometry.cc), so the poster's extent is p . e + s +- w / 2.
      Poster poster;
      poster.u0 = p.dot(e) + s - w / 2;
      poster.u1 = p.dot(e) + s + w / 2;
      poster.v0 = zc - h / 2;
      poster.v1 = zc + h / 2;
      for (Vec3& c : poster.colors) c = Vec3(Uniform(rng, 0.04, 0.85), Uniform(rng, 0.04, 0.85), Uniform(rng, 0.04, 0.85));
      poster.seed = rng();
      wall.posters.push_back(poster);
      ++placed;
      break;
    }
  }
}

}  // namespace atlasgs
