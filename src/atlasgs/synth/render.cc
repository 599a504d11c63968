#include "atlasgs/synth/render.h"

#include <algorithm>

#include "atlasgs/synth/lighting.h"
#include "atlasgs/synth/noise.h"
#include "atlasgs/synth/texture.h"

namespace atlasgs {

namespace {
Eigen::Vector3d SkyRadiance(const SynthScene& scene, const Eigen::Vector3d& dir_local) {
  const double up = std::clamp(dir_local.normalized().z(), 0.0, 1.0);
  const Eigen::Vector3d horizon(0.85, 0.87, 0.9);
  return horizon + std::sqrt(up) * (scene.sky_color - horizon);
}
}  // namespace

ViewRender RenderView(const SynthScene& scene, const RayCaster& caster, const Camera& camera, int aa_grid,
                      uint64_t seed) {
  RenderSettings settings;
  settings.aa_grid = aa_grid;
  return RenderView(scene, caster, camera, settings, seed);
}

ViewRender RenderView(const SynthScene& scene, const RayCaster& caster, const Camera& camera,
                      const RenderSettings& settings, uint64_t seed) {
  const int aa_grid = settings.aa_grid;
  const bool soft = settings.lighting == LightingMode::kSoft;
  const Intrinsics& k = camera.intrinsics;
  const int w = k.width, h = k.height;
  ViewRender out;
  out.width = w;
  out.height = h;
  out.rgb.width = w;
  out.rgb.height = h;
  out.rgb.channels = 3;
  out.rgb.pixels.assign(static_cast<size_t>(w) * h * 3, 0);
  out.linear.assign(static_cast<size_t>(w) * h * 3, 0.f);
  if (soft) out.simple_rgb = out.rgb;
  out.depth.assign(static_cast<size_t>(w) * h, 0.f);
  out.normal.assign(static_cast<size_t>(w) * h * 3, 0.f);
  out.label.assign(static_cast<size_t>(w) * h, kLabelNone);
  out.face.assign(static_cast<size_t>(w) * h, -1);

  const Eigen::Matrix3d world_from_cam = camera.cam_from_world.rotation.transpose();
  const Eigen::Matrix3d& cam_from_world = camera.cam_from_world.rotation;
  const Eigen::Vector3d origin = camera.Center();
  const Rigid3 local_from_world = scene.world_from_local.Inverse();
  const Eigen::Vector3d eye_local = local_from_world * origin;
  const int samples = aa_grid * aa_grid;

#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const size_t pix = static_cast<size_t>(y) * w + x;
      // Pixel-centre ray: ground truth.
      const Eigen::Vector3d d_cam((x + 0.5 - k.cx) / k.fx, (y + 0.5 - k.cy) / k.fy, 1.0);
      const RayHit centre = caster.Intersect(origin, world_from_cam * d_cam);
      if (centre.Hit()) {
        out.depth[pix] = static_cast<float>(centre.t);  // unit-z direction: t is the z-depth
        Eigen::Vector3d n = cam_from_world * scene.face_normals[centre.face];
        if (n.dot(d_cam) > 0) n = -n;
        for (int c = 0; c < 3; ++c) out.normal[3 * pix + c] = static_cast<float>(n[c]);
        out.label[pix] = scene.face_labels[centre.face];
        out.face[pix] = centre.face;
      }
      // Colour: stratified jittered samples.
      Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum_simple = Eigen::Vector3d::Zero();
      for (int s = 0; s < samples; ++s) {
        const uint64_t hsh = synth_noise::Hash(seed, pix, static_cast<uint64_t>(s));
        const double jx = (s % aa_grid + synth_noise::Unit(hsh)) / aa_grid;
        const double jy = (s / aa_grid + synth_noise::Unit(synth_noise::Mix(hsh))) / aa_grid;
        const Eigen::Vector3d dc((x + jx - k.cx) / k.fx, (y + jy - k.cy) / k.fy, 1.0);
        const Eigen::Vector3d dw = world_from_cam * dc;
        const RayHit hit = caster.Intersect(origin, dw);
        if (hit.Hit()) {
          const Eigen::Vector3d p_world = origin + hit.t * dw;
          const Eigen::Vector3d p_local = local_from_world * p_world;
          if (soft) {
            const Eigen::Vector3d albedo = SynthAlbedo(scene, hit.face, p_local);
            sum += albedo * SynthIrradianceSoft(scene, caster, settings.soft, hit.face, p_world, p_local, eye_local,
                                                hsh, s, samples);
            sum_simple += albedo * SynthIrradiance(scene, hit.face, p_local, eye_local);
          } else {
            sum += SynthShade(scene, hit.face, p_local, eye_local);
          }
        } else {
          const Eigen::Vector3d sky = SkyRadiance(scene, local_from_world.rotation * dw);
          sum += sky;
          sum_simple += sky;
        }
      }
      sum /= samples;
      for (int c = 0; c < 3; ++c) {
        out.rgb.pixels[3 * pix + c] = LinearToU8(sum[c]);
        out.linear[3 * pix + c] = static_cast<float>(sum[c]);
        if (soft) out.simple_rgb.pixels[3 * pix + c] = LinearToU8(sum_simple[c] / samples);
      }
    }
  }
  return out;
}

}  // namespace atlasgs
