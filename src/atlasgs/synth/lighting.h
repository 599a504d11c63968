// Soft lighting of `--lighting soft` (parameters in SoftLightingModel, synth/options.h): the irradiance
// of `SynthIrradiance` (texture.h) with visibility, so that furniture and buildings cast soft shadows and
// corners darken, as in a path-traced render.
//
// * Each room point light is a sphere of radius R: per shading sample, `shadow_rays` points are drawn
//   on the disk the sphere covers as seen from the shaded point, and each contributes the point-light
//   term of SynthShade times its visibility (an Embree occlusion ray), divided by `shadow_rays`.
// * The street's sun is a cone of half-angle `sun_half_angle_deg` sampled the same way.
// * Indirect light stays the ambient term, scaled by 1 - ao_strength * (occluded fraction of
//   `ao_rays` cosine-weighted hemisphere rays within the AO distance): ambient occlusion.
// A pixel's aa^2 shading samples take different angular strata of the light disks and of the
// hemisphere, so one pixel sees aa^2 * shadow_rays light positions. Every draw is keyed by the
// sample's hash, so the image is the same for any thread count.
#pragma once

#include <Eigen/Core>

#include <cstdint>

#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/options.h"
#include "atlasgs/synth/raycaster.h"

namespace atlasgs {

// Irradiance of `face` at `x_world` (= world_from_local * x_local) seen from `eye_local` (radiance =
// albedo * irradiance). `sample` in [0, num_samples) is the index of this shading sample within its
// pixel, `h` its hash.
double SynthIrradianceSoft(const SynthScene& scene, const RayCaster& caster, const SoftLightingModel& model,
                           int face, const Eigen::Vector3d& x_world, const Eigen::Vector3d& x_local,
                           const Eigen::Vector3d& eye_local, uint64_t h, int sample, int num_samples);

}  // namespace atlasgs
