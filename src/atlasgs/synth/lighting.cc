#include "atlasgs/synth/lighting.h"

#include <cmath>
#include <limits>

#include "atlasgs/synth/noise.h"
#include "atlasgs/synth/texture.h"  // the irradiance terms

namespace atlasgs {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Vec3 = Eigen::Vector3d;
using synth_noise::Hash;
using synth_noise::Mix;
using synth_noise::Unit;

// Two unit vectors completing unit `n` to an orthonormal basis.
void Basis(const Vec3& n, Vec3* t1, Vec3* t2) {
  const Vec3 a = std::abs(n.x()) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  *t1 = n.cross(a).normalized();
  *t2 = n.cross(*t1);
}

// Point `k` of `count` on the unit disk: angle stratified (stratum k), radius uniform in area.
Eigen::Vector2d DiskSample(uint64_t h, int k, int count) {
  const double phi = 2 * kPi * (k + Unit(h)) / count, r = std::sqrt(Unit(Mix(h)));
  return {r * std::cos(phi), r * std::sin(phi)};
}

}  // namespace

double SynthIrradianceSoft(const SynthScene& scene, const RayCaster& caster, const SoftLightingModel& model,
                           int face, const Vec3& x_world, const Vec3& x_local, const Vec3& eye_local, uint64_t h,
                           int sample, int num_samples) {
  const Rigid3& world_from_local = scene.world_from_local;
  Vec3 n = scene.face_normals[face];  // world
  if ((world_from_local.rotation.transpose() * n).dot(eye_local - x_local) < 0) n = -n;
  const Vec3 n_local = world_from_local.rotation.transpose() * n;
  // Rays leave from just off the surface: the float BVH is within ~1e-7 |x| of the double plane.
  const Vec3 origin = x_world + (1e-4 + 1e-5 * x_world.norm()) * n;
  Vec3 t1, t2;
  Basis(n, &t1, &t2);

  // Ambient occlusion of the indirect (ambient) term.
  const double ao_distance =
      scene.type == SynthSceneType::kRoom ? model.room_ao_distance_m : model.street_ao_distance_m;
  int occluded = 0;
  const int ao_count = num_samples * model.ao_rays;
  for (int j = 0; j < model.ao_rays; ++j) {
    const Eigen::Vector2d d = DiskSample(Hash(h, 7001, j), sample * model.ao_rays + j, ao_count);
    const Vec3 dir = d.x() * t1 + d.y() * t2 + std::sqrt(std::max(0.0, 1 - d.squaredNorm())) * n;  // cosine-weighted
    occluded += caster.Occluded(origin, dir, ao_distance);
  }
  const double ao = model.ao_rays > 0 ? 1 - model.ao_strength * occluded / model.ao_rays : 1.0;
  double irradiance = AmbientIrradiance(scene, n_local) * ao;

  const int light_count = num_samples * model.shadow_rays;
  for (size_t l = 0; l < scene.lights.size(); ++l) {
    const SynthLight& light = scene.lights[l];
    double sum = 0;
    if (light.directional) {
      const Vec3 sun = world_from_local.rotation * light.position_local;
      if (n.dot(sun) <= 0) continue;
      Vec3 s1, s2;
      Basis(sun, &s1, &s2);
      const double spread = std::tan(model.sun_half_angle_deg * kPi / 180);
      for (int j = 0; j < model.shadow_rays; ++j) {
        const Eigen::Vector2d d = DiskSample(Hash(h, 7100 + l, j), sample * model.shadow_rays + j, light_count);
        const Vec3 dir = (sun + spread * (d.x() * s1 + d.y() * s2)).normalized();
        if (!caster.Occluded(origin, dir, std::numeric_limits<double>::infinity()))
          sum += DirectionalLightIrradiance(light.intensity, n, dir);
      }
    } else {
      const Vec3 centre = world_from_local * light.position_local;
      Vec3 s1, s2;
      Basis((centre - x_world).normalized(), &s1, &s2);
      for (int j = 0; j < model.shadow_rays; ++j) {
        const Eigen::Vector2d d = DiskSample(Hash(h, 7100 + l, j), sample * model.shadow_rays + j, light_count);
        const Vec3 on_light = centre + model.light_radius_m * (d.x() * s1 + d.y() * s2);
        const double e = PointLightIrradiance(light.intensity, n, on_light - x_world);
        // The ray stops just short of the light sample (t = 1 is the sample).
        if (e > 0 && !caster.Occluded(origin, on_light - origin, 0.999)) sum += e;
      }
    }
    if (model.shadow_rays > 0) irradiance += sum / model.shadow_rays;
  }
  return irradiance;
}

}  // namespace atlasgs
