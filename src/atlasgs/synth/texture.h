// Procedural materials and shading of the synthetic scenes.
//
// Albedos are functions of the face's local (u, v) coordinates in metres. Floors, furniture and
// facades carry strong multi-scale detail (plank seams and grain, tile grout and speckle, woven
// fabric, windows), walls and ceilings only faint noise (~2 %; `--texture low`: 0.5 %, with posters),
// as in real interiors. Shading is
// Lambertian, two-sided, with point lights (room) or a sun (street) plus an ambient term, without
// shadows: every visible surface receives at least `ambient` so no region is black.
#pragma once

#include <Eigen/Core>

#include "atlasgs/synth/geometry.h"

namespace atlasgs {

// Linear RGB albedo of `face` at the local-frame point `x_local`.
Eigen::Vector3d SynthAlbedo(const SynthScene& scene, int face, const Eigen::Vector3d& x_local);
// Linear RGB radiance seen from `eye_local` (the normal is flipped to face the eye): the albedo times
// SynthIrradiance, the irradiance of the scene's lights and ambient, without shadows.
Eigen::Vector3d SynthShade(const SynthScene& scene, int face, const Eigen::Vector3d& x_local,
                           const Eigen::Vector3d& eye_local);
double SynthIrradiance(const SynthScene& scene, int face, const Eigen::Vector3d& x_local,
                       const Eigen::Vector3d& eye_local);
// The terms of SynthShade's irradiance (shared with the soft lighting of synth/lighting.h): ambient
// for the surface normal `n_local`; a point light of `intensity` at `to_light` from the surface; a
// directional light towards unit `dir`; `n` is the unit normal facing the eye, in the frame of
// `to_light` / `dir`.
double AmbientIrradiance(const SynthScene& scene, const Eigen::Vector3d& n_local);
double PointLightIrradiance(double intensity, const Eigen::Vector3d& n, const Eigen::Vector3d& to_light);
double DirectionalLightIrradiance(double intensity, const Eigen::Vector3d& n, const Eigen::Vector3d& dir);
// Mean albedo of a material (used for mesh vertex colours).
Eigen::Vector3d MaterialMeanColor(const Material& material);
// Linear to 8-bit sRGB-like (gamma 2.2).
uint8_t LinearToU8(double v);

}  // namespace atlasgs
