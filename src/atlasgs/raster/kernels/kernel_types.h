// Plain-array types shared by the CPU surfel-rasterizer kernels (no torch). Everything is templated
// on the scalar S (float for training, double for the gradient tests).
//
// Conventions: camera frame OpenCV (z forward), cam_from_world pose, COLMAP pixel convention (the
// centre of pixel (i, j) is at (i + 0.5, j + 0.5)); all arrays are row-major, images [H, W, C].
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "atlasgs/util/error.h"

namespace atlasgs::raster_kernels {

inline constexpr int kTileSize = 16;
inline constexpr int kTilePixels = kTileSize * kTileSize;
inline constexpr int kNumSemantics = 4;
// Standard deviation (px) of the screen-space low-pass filter; 2 = 1 / kFilterSize^2 is the
// reference's FilterInvSquare (rho2d = 2 |x - centre|^2).
inline constexpr double kFilterSize = 0.70710678118654752;
inline constexpr double kFilterInvSquare = 2.0;

// The depth (expected, median, distortion) of a pixel where the low-pass filter draws a surfel
// (rho2d < rho3d); see RasterSettings::low_pass_depth.
enum class LowPassDepth {
  kIntersection,  // the ray-plane intersection's, wherever it lies (e0ed020)
  kCentre,        // the centre's view z (hbb1/diff-surfel-rasterization's INTERSECT_DEPTH variant)
  kClamped,       // the intersection's, moved along the plane to the disk rho3d <= 2 ln(1 / alpha_min)
};

inline const char* LowPassDepthName(LowPassDepth mode) {
  switch (mode) {
    case LowPassDepth::kIntersection: return "intersection";
    case LowPassDepth::kCentre: return "centre";
    case LowPassDepth::kClamped: return "clamped";
  }
  return "?";
}

// "intersection", "centre" or "clamped"; throws atlasgs::Error naming the valid values otherwise.
// Header-only, so that option parsing needs no rasterizer library.
inline LowPassDepth ParseLowPassDepth(const std::string& name) {
  for (const LowPassDepth mode : {LowPassDepth::kIntersection, LowPassDepth::kCentre, LowPassDepth::kClamped})
    if (name == LowPassDepthName(mode)) return mode;
  throw Error(StrCat("low_pass_depth must be 'intersection', 'centre' or 'clamped', got '", name, "'"));
}

// The disk's radius (in units of the surfel's scales) beyond which no 3D Gaussian evaluation reaches
// alpha_min: in the 3D branch every blended pixel lies within it, so the clamp acts only where the
// low-pass filter draws.
inline double LowPassDepthRadius(double alpha_min) { return std::sqrt(2.0 * std::log(1.0 / alpha_min)); }

// Constants and switches; the defaults are those of AtlasGS (diff-surfel-rasterization e0ed020 with
// TIGHTBBOX = 1, NUM_SEMANTICS = 4, detach_sem = True), except low_pass_depth.
struct KernelOptions {
  double near_plane = 0.2;          // centre cull and per-pixel intersection cull (view z)
  double far_plane = 100.0;         // only used by the distortion depth mapping
  double alpha_max = 0.99;          // alpha clamp
  double alpha_min = 1.0 / 255.0;   // skip contributions below this alpha
  double min_transmittance = 1e-4;  // stop (without blending) when T would fall below this
  bool tight_bbox = true;           // opacity-aware cutoff sqrt(max(9 + 2 ln o, 1e-6)) instead of 3
  bool low_pass_filter = true;      // rho = min(rho3d, 2 |dx|^2)
  LowPassDepth low_pass_depth = LowPassDepth::kClamped;
  bool detach_semantics = true;     // semantic channels add nothing to dL/dalpha
  int num_threads = 0;              // OpenMP threads; 0 = OpenMP default
};

template <typename S>
struct CameraParams {
  int width = 0, height = 0;
  S fx = 0, fy = 0, cx = 0, cy = 0;
  S rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // cam_from_world rotation, row-major
  S translation[3] = {0, 0, 0};                 // cam_from_world translation
  S background[3] = {0, 0, 0};
};

// Per-surfel inputs, row-major. Quaternions are (w, x, y, z) of any positive norm (normalised
// inside, with gradient). semantics may be null (treated as zeros, no gradient).
template <typename S>
struct SurfelInputs {
  int64_t count = 0;
  const S* means = nullptr;      // [N, 3] world
  const S* scales = nullptr;     // [N, 2] (s_u, s_v), already activated
  const S* quats = nullptr;      // [N, 4]
  const S* opacities = nullptr;  // [N]
  const S* colors = nullptr;     // [N, 3]
  const S* semantics = nullptr;  // [N, 4]
};

// Rendered images, [H, W] or [H, W, C]. Every pointer must be valid.
template <typename S>
struct ImageOutputs {
  S* color = nullptr;         // [H, W, 3]  sum w c + T bg
  S* depth_sum = nullptr;     // [H, W]     sum w z
  S* alpha = nullptr;         // [H, W]     1 - T
  S* normal = nullptr;        // [H, W, 3]  sum w n (view space, facing the camera)
  S* median_depth = nullptr;  // [H, W]     z of the last surfel blended while T > 0.5 (0 if none)
  S* distortion = nullptr;    // [H, W]     sum_{i>j} w_i w_j (m_i - m_j)^2
  S* semantics = nullptr;     // [H, W, 4]  sum w p
};

// dL/d(outputs); a null pointer means a zero gradient for that output.
template <typename S>
struct ImageGrads {
  const S* color = nullptr;
  const S* depth_sum = nullptr;
  const S* alpha = nullptr;
  const S* normal = nullptr;
  const S* median_depth = nullptr;
  const S* distortion = nullptr;
  const S* semantics = nullptr;
};

// dL/d(inputs), same shapes as SurfelInputs (overwritten, not accumulated). grad2d [N, 2] is the
// densification statistic (see SplatGrad::kGrowth and ProjectSurfelBackward); semantics may be
// null.
template <typename S>
struct SurfelGrads {
  S* means = nullptr;
  S* scales = nullptr;
  S* quats = nullptr;
  S* opacities = nullptr;
  S* colors = nullptr;
  S* semantics = nullptr;
  S* grad2d = nullptr;
};

// What the pixel kernels read per visible surfel (the CPU analogue of the reference's shared
// memory batch). H = K [R_cw s_u t_u | R_cw s_v t_v | R_cw p + t_cw], rows tu, tv, tw, is stored
// relative to the integer pixel origin (origin_x, origin_y) near the projected centre (the rows
// tu - origin_x tw, tv - origin_y tw): pixel coordinates in the kernels are then small numbers and
// float keeps ~1e-6 relative accuracy at any image size (otherwise x tw - tu cancels).
template <typename S>
struct Splat {
  S tu[3], tv[3], tw[3];
  S center[2];  // AABB centre = low-pass centre ("mean2D" of the reference), relative to origin
  int32_t origin_x, origin_y;
  S normal[3];  // view space, flipped to face the camera
  S opacity;
  S color[3];
  S semantics[kNumSemantics];
  S depth;  // view z of the centre, the sort key
  // Inclusive pixel range of the support rectangle |x - centre| <= extent, clipped to the image.
  int32_t x0, x1, y0, y1;
  int32_t source;  // index into SurfelInputs
  int32_t radius;  // ceil(max extent), the reference's radii output
};

// Layout of the per-splat gradient accumulated over pixels by the backward tile kernel.
struct SplatGrad {
  static constexpr int kTu = 0, kTv = 3, kTw = 6, kCenter = 9, kNormal = 11, kOpacity = 14,
                       kColor = 15, kSemantics = 18, kGrowth = 22, kSize = 24;
};

// Counters for the benchmark.
struct RasterStats {
  int64_t visible = 0;      // surfels with a non-empty support
  int64_t tile_pairs = 0;   // (surfel, tile) pairs binned
  int64_t pixel_evals = 0;  // (surfel, pixel) pairs evaluated in the pixel loops
};

}  // namespace atlasgs::raster_kernels
