// Gaussian-splat PLY export (`atlasgs export-splats`): the surfels of a trained run in the binary
// little-endian PLY layout of 3DGS (graphdeco-inria), which splat viewers (SuperSplat, antimatter15
// splat, gsplat-based viewers) open. One vertex per surfel, float32 properties in this order:
//   x y z            centre
//   nx ny nz         the surfel normal (third axis of the rotation; 3DGS writes zeros, viewers ignore it)
//   f_dc_0..2        SH DC coefficient per channel: (rgb - 0.5) / C0, C0 = 0.28209479177387814
//   f_rest_0..3K-1   higher SH bands, channel-major (f_rest_{c*K + k}), K = (degree+1)^2 - 1; omitted
//                    for degree 0 (the anchor model's view-dependent MLP colour is baked to DC)
//   opacity          logit of the opacity
//   scale_0..2       log scales: the two surfel axes, then log(max(1e-4 * max(s0, s1), 1e-7)) for the
//                    flat third axis (a thin disc that 3D-Gaussian viewers render as the surfel)
//   rot_0..3         unit quaternion (w, x, y, z); the surfel spans columns 0 and 1 of R(q)
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <vector>

namespace atlasgs {

inline constexpr double kShC0 = 0.28209479177387814;

struct SplatCloud {
  std::vector<Eigen::Vector3f> positions, normals;
  std::vector<Eigen::Vector3f> sh_dc;     // per channel
  int sh_degree = 0;                      // 0..3
  std::vector<float> sh_rest;             // N x 3 x K, channel-major per splat (the PLY order)
  std::vector<float> opacity_logit;
  std::vector<Eigen::Vector3f> log_scales;
  std::vector<Eigen::Vector4f> rotations;  // (w, x, y, z), unit

  size_t size() const { return positions.size(); }
  int RestPerChannel() const { return (sh_degree + 1) * (sh_degree + 1) - 1; }
};

struct SplatExportOptions {
  // Anchor model: every anchor's surfels with opacity > 0 are decoded with the view direction from
  // this point (default: the mean training-camera centre, i.e. colours as seen from the middle of
  // the capture). Ignored for the 2dgs model, whose SH coefficients are exported as they are.
  std::optional<Eigen::Vector3d> viewpoint;
  // Pad the SH bands up to degree 3 with zeros (45 f_rest), for viewers that expect them.
  bool pad_sh_to_degree3 = false;
  int64_t anchors_per_chunk = 100000;  // decoding memory bound
  void Validate() const;
};

// Splats of the latest checkpoint of a run folder (either model).
SplatCloud SplatsFromRun(const std::filesystem::path& run_dir, const SplatExportOptions& options = {});

// Third log-scale of a flat surfel (see the header comment).
float FlatThirdLogScale(float log_s0, float log_s1);

// Writes the PLY (atomically: a .tmp file renamed into place).
void WriteSplatPly(const std::filesystem::path& path, const SplatCloud& splats);

}  // namespace atlasgs
