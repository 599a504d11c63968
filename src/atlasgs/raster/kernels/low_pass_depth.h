// The depth of a pixel where the low-pass filter draws a surfel (KernelOptions::low_pass_depth),
// lane-wise, shared by the tile kernels' forward and backward. The depth is
//   z = tw2 + share * (z_hit - tw2),   z_hit = u tw0 + v tw1 + tw2 (the ray-plane intersection),
// with share = 1 (kIntersection, and every pixel of the 3D branch), 0 (kCentre) or
// min(1, radius / |(u, v)|) (kClamped: the intersection moved along the plane to the disk of that
// radius, so the depth stays on the surfel's reach, is continuous, and its gradient w.r.t. the
// rotation stays bounded as the surfel turns edge-on).
#pragma once

#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/raster/kernels/simd_pair.h"

namespace atlasgs::raster_kernels {
inline namespace ATLASGS_RASTER_ISA {

template <typename S>
struct LowPassDepthLanes {
  simd::Pair<S> z;
  simd::Pair<S> share;    // dz / dz_hit with the share held fixed
  simd::MaskPair<S> clamped;  // lanes where the share is radius / |(u, v)| < 1 and so depends on (u, v)
};

// use_2d: the low-pass filter's lanes; rho3 = u^2 + v^2. A non-finite clamped depth (a ray nearly
// parallel to the plane, z_hit infinite) takes the centre's.
template <typename S>
inline LowPassDepthLanes<S> LowPassDepthOf(LowPassDepth mode, const simd::MaskPair<S>& use_2d,
                                           const simd::Pair<S>& z_hit, const simd::Pair<S>& rho3, S tw2,
                                           S radius) {
  using PV = simd::Pair<S>;
  using PM = simd::MaskPair<S>;
  const PV one = simd::Splat2(S(1)), zero = simd::Splat2(S(0)), centre = simd::Splat2(tw2);
  if (mode == LowPassDepth::kIntersection) return {z_hit, one, PM{}};
  if (mode == LowPassDepth::kCentre) return {simd::Select(use_2d, centre, z_hit), simd::Select(use_2d, zero, one), PM{}};
  const PM far = use_2d & (rho3 > radius * radius);
  if (!simd::Any(far)) return {z_hit, one, PM{}};
  const PV share = simd::Select(far, radius / simd::Sqrt(simd::Select(far, rho3, one)), one);
  const PV z_clamped = tw2 + share * (z_hit - tw2);
  const PM finite = z_clamped == z_clamped;
  const PM clamped = far & finite;
  return {simd::Select(far, simd::Select(finite, z_clamped, centre), z_hit),
          simd::Select(far, simd::Select(finite, share, zero), one), clamped};
}

}  // namespace ATLASGS_RASTER_ISA
}  // namespace atlasgs::raster_kernels
