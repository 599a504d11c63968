// Backward of one tile (building-blocks A7.1-A7.2): back to front over the same depth-sorted
// list, re-using the forward's per-pixel state (final T, M1, M2, last and median contributor), no
// re-sorting. T is recovered by division, as in the reference. The gradient of each splat is
// reduced over the tile's pixels in registers and written once per (tile, splat) pair (no
// atomics; the caller reduces the pairs of each splat).
//
// Exactness (differences from the reference backward): the alpha clamp has zero gradient where
// it is active; in the low-pass branch the depth z (LowPassDepth kIntersection, kClamped) still
// depends on (u, v), so dL/dz is also pushed through the ray-splat intersection (the reference only
// adds dL/dz (u, v, 1) to Tw).
#pragma once

#include <algorithm>

#include "atlasgs/raster/kernels/fast_math.h"
#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/raster/kernels/simd.h"
#include "atlasgs/raster/kernels/tile_forward.h"

namespace atlasgs::raster_kernels {

template <typename S>
struct alignas(64) BackwardTileScratch {
  // Inputs per pixel.
  S dcolor[3][kPlanePixels], ddepth[kPlanePixels], dalpha[kPlanePixels], dnormal[3][kPlanePixels];
  S dmedian[kPlanePixels], ddist[kPlanePixels], dsem[kNumSemantics][kPlanePixels];
  S bg_dot[kPlanePixels], final_t[kPlanePixels], final_a[kPlanePixels], m1[kPlanePixels], m2[kPlanePixels];
  S last[kPlanePixels], median[kPlanePixels];
  // Running state: T and the "behind" accumulators (value blended behind the current surfel,
  // normalised by the transmittance in front of it).
  S t[kPlanePixels], b_color[3][kPlanePixels], b_depth[kPlanePixels], b_alpha[kPlanePixels];
  S b_normal[3][kPlanePixels], b_sem[kNumSemantics][kPlanePixels], b_dist[kPlanePixels];
};

namespace detail {
template <typename S>
inline void LoadPixelGrad(const S* src, int64_t pix, int channels, S* const* dst, int p) {
  for (int k = 0; k < channels; ++k) dst[k][p] = src ? src[channels * pix + k] : S(0);
}
}  // namespace detail

inline namespace ATLASGS_RASTER_ISA {

// acc: [count, SplatGrad::kSize], row idx receives the gradient of list[idx] from this tile
// (every row is written).
template <typename S>
int64_t BackwardTile(const Splat<S>* splats, const int32_t* list, int count, int tile_x, int tile_y,
                     const CameraParams<S>& cam, const KernelOptions& opt,
                     const PixelState<S>& state, const ImageGrads<S>& grads,
                     BackwardTileScratch<S>& st, S* acc) {
  const int ox = tile_x * kTileSize, oy = tile_y * kTileSize;
  const int tw_px = std::min(kTileSize, cam.width - ox), th_px = std::min(kTileSize, cam.height - oy);
  int max_last = 0;
  S* dcolor[3] = {st.dcolor[0], st.dcolor[1], st.dcolor[2]};
  S* dnormal[3] = {st.dnormal[0], st.dnormal[1], st.dnormal[2]};
  S* dsem[4] = {st.dsem[0], st.dsem[1], st.dsem[2], st.dsem[3]};
  S* ddepth[1] = {st.ddepth};
  S* dalpha[1] = {st.dalpha};
  S* dmedian[1] = {st.dmedian};
  S* ddist[1] = {st.ddist};
  for (int p = 0; p < kTilePixels; ++p) {
    const int r = p / kTileSize, c = p % kTileSize;
    const bool inside = r < th_px && c < tw_px;
    const int64_t pix = inside ? int64_t(oy + r) * cam.width + (ox + c) : 0;
    if (inside) {
      detail::LoadPixelGrad(grads.color, pix, 3, dcolor, p);
      detail::LoadPixelGrad(grads.normal, pix, 3, dnormal, p);
      detail::LoadPixelGrad(grads.semantics, pix, kNumSemantics, dsem, p);
      detail::LoadPixelGrad(grads.depth_sum, pix, 1, ddepth, p);
      detail::LoadPixelGrad(grads.alpha, pix, 1, dalpha, p);
      detail::LoadPixelGrad(grads.median_depth, pix, 1, dmedian, p);
      detail::LoadPixelGrad(grads.distortion, pix, 1, ddist, p);
      st.final_t[p] = state.final_t[pix];
      st.m1[p] = state.m1[pix];
      st.m2[p] = state.m2[pix];
      st.last[p] = S(state.last[pix]);
      st.median[p] = S(state.median[pix]);
      max_last = std::max(max_last, int(state.last[pix]));
    } else {
      for (int k = 0; k < 3; ++k) st.dcolor[k][p] = st.dnormal[k][p] = 0;
      for (int k = 0; k < kNumSemantics; ++k) st.dsem[k][p] = 0;
      st.ddepth[p] = st.dalpha[p] = st.dmedian[p] = st.ddist[p] = 0;
      st.final_t[p] = 1;
      st.m1[p] = st.m2[p] = st.last[p] = 0;
      st.median[p] = -1;
    }
    st.final_a[p] = S(1) - st.final_t[p];
    st.bg_dot[p] = st.dcolor[0][p] * cam.background[0] + st.dcolor[1][p] * cam.background[1] +
                   st.dcolor[2][p] * cam.background[2];
    st.t[p] = st.final_t[p];
    for (int k = 0; k < 3; ++k) st.b_color[k][p] = st.b_normal[k][p] = 0;
    for (int k = 0; k < kNumSemantics; ++k) st.b_sem[k][p] = 0;
    st.b_depth[p] = st.b_alpha[p] = st.b_dist[p] = 0;
  }
  max_last = std::min(max_last, count);
  std::fill(acc + int64_t(max_last) * SplatGrad::kSize, acc + int64_t(count) * SplatGrad::kSize, S(0));
  const S near = S(opt.near_plane), far = S(opt.far_plane);
  const S m_scale = far / (far - near);
  const S dm_scale = far * near / (far - near);
  const S alpha_max = S(opt.alpha_max), alpha_min = S(opt.alpha_min);
  const bool low_pass = opt.low_pass_filter;
  const LowPassDepth depth_mode = opt.low_pass_depth;
  const S depth_radius = S(LowPassDepthRadius(opt.alpha_min));
  const bool sem_alpha = !opt.detach_semantics;
  using VV = simd::V<S>;
  using MV = simd::M<S>;
  constexpr int kLanes = simd::kLanes;
  const VV lane_offset = simd::Iota<S>() + S(0.5);
  const MV lane_index = simd::IotaMask<S>();
  const VV one = simd::Splat(S(1)), zero = simd::Splat(S(0)), alpha_maxv = simd::Splat(alpha_max);
  int64_t evals = 0;
  for (int idx = max_last - 1; idx >= 0; --idx) {
    const int32_t splat_index = list[idx];
    const Splat<S>& g = splats[splat_index];
    if (idx >= 2) __builtin_prefetch(&splats[list[idx - 2]]);  // hides the gather latency
    const int c0 = std::max(g.x0 - ox, 0), c1 = std::min(g.x1 - ox, tw_px - 1);
    const int r0 = std::max(g.y0 - oy, 0), r1 = std::min(g.y1 - oy, th_px - 1);
    S* dst = acc + int64_t(idx) * SplatGrad::kSize;
    if (c0 > c1 || r0 > r1) {
      std::fill(dst, dst + SplatGrad::kSize, S(0));
      continue;
    }
    const VV fidxv = simd::Splat(S(idx));
    const S tu0 = g.tu[0], tu1 = g.tu[1], tu2 = g.tu[2];
    const S tw0 = g.tw[0], tw1 = g.tw[1], tw2 = g.tw[2];
    const S gcx = g.center[0], gcy = g.center[1], opacity = g.opacity;
    const int origin_x = g.origin_x;
    const S col0 = g.color[0], col1 = g.color[1], col2 = g.color[2];
    const S n0 = g.normal[0], n1 = g.normal[1], n2 = g.normal[2];
    const S s0 = g.semantics[0], s1 = g.semantics[1], s2 = g.semantics[2], s3 = g.semantics[3];
    VV a_tu0 = zero, a_tu1 = zero, a_tu2 = zero, a_tv0 = zero, a_tv1 = zero, a_tv2 = zero,
       a_tw0 = zero, a_tw1 = zero, a_tw2 = zero, a_cx = zero, a_cy = zero, a_n0 = zero, a_n1 = zero,
       a_n2 = zero, a_o = zero, a_c0 = zero, a_c1 = zero, a_c2 = zero, a_s0 = zero, a_s1 = zero,
       a_s2 = zero, a_s3 = zero, a_gu = zero, a_gv = zero;
    for (int r = r0; r <= r1; ++r) {
      const S y = S(oy + r - g.origin_y) + S(0.5);  // relative to the splat origin
      const S l0 = y * g.tw[0] - g.tv[0], l1 = y * g.tw[1] - g.tv[1], l2 = y * g.tw[2] - g.tv[2];
      const S ax = tw1 * l2 - tw2 * l1, ay = tw2 * l0 - tw0 * l2, az = tw0 * l1 - tw1 * l0;
      const S bx = tu1 * l2 - tu2 * l1, by = tu2 * l0 - tu0 * l2, bz = tu0 * l1 - tu1 * l0;
      const S dy = gcy - y;
      const S dy_sq = dy * dy;
      for (int h = c0 / kLanes; h <= c1 / kLanes; ++h) {
        const int cbase = h * kLanes;
        const int p = r * kTileSize + cbase;
        const MV cols = lane_index + cbase;
        const MV in_range = (cols >= c0) & (cols <= c1) & (fidxv < simd::Load(st.last + p));
        if (!simd::Any<S>(in_range)) continue;
        const VV x = lane_offset + S(ox + cbase - origin_x);
        const VV pxh = x * ax - bx, pyh = x * ay - by, pzh = x * az - bz;
        const MV pz_ok = pzh != S(0);
        const VV inv = S(1) / (pz_ok ? pzh : one);
        const VV u = pxh * inv, v = pyh * inv;
        const VV rho3 = u * u + v * v;
        const VV dx = gcx - x;
        const VV rho2 = S(kFilterInvSquare) * (dx * dx + dy_sq);
        const MV use_2d = low_pass ? MV(rho2 < rho3) : MV{};
        const VV rho = use_2d ? rho2 : rho3;
        const VV z_hit = u * tw0 + v * tw1 + tw2;
        const LowPassDepthLanes<S> depth = LowPassDepthOf<S>(depth_mode, use_2d, z_hit, rho3, tw2, depth_radius);
        const VV z = depth.z;
        const VV gauss = simd::Exp(S(-0.5) * rho);
        const VV alpha_raw = opacity * gauss;
        const MV clamped = alpha_raw > alpha_max;
        const VV alpha = clamped ? alpha_maxv : alpha_raw;
        const MV valid = in_range & pz_ok & (z >= near) & (alpha >= alpha_min);
        if (!simd::Any<S>(valid)) continue;
        const VV a = valid ? alpha : zero;
        const VV one_minus_a = S(1) - a;
        const VV t_now = simd::Load(st.t + p);
        const VV inv_oma = S(1) / one_minus_a;
        const VV t_i = t_now * inv_oma;  // T before this surfel
        const VV w = a * t_i;
        const VV zs = valid ? z : one;
        const VV inv_z = S(1) / zs;
        const VV m = m_scale * (S(1) - near * inv_z);
        const VV final_a = simd::Load(st.final_a + p), m1 = simd::Load(st.m1 + p);
        const VV dc0 = simd::Load(st.dcolor[0] + p), dc1 = simd::Load(st.dcolor[1] + p),
                 dc2 = simd::Load(st.dcolor[2] + p);
        const VV dn0 = simd::Load(st.dnormal[0] + p), dn1 = simd::Load(st.dnormal[1] + p),
                 dn2 = simd::Load(st.dnormal[2] + p);
        const VV ds0 = simd::Load(st.dsem[0] + p), ds1 = simd::Load(st.dsem[1] + p),
                 ds2 = simd::Load(st.dsem[2] + p), ds3 = simd::Load(st.dsem[3] + p);
        const VV ddep = simd::Load(st.ddepth + p), ddist = simd::Load(st.ddist + p);
        VV bc0 = simd::Load(st.b_color[0] + p), bc1 = simd::Load(st.b_color[1] + p),
           bc2 = simd::Load(st.b_color[2] + p);
        VV bn0 = simd::Load(st.b_normal[0] + p), bn1 = simd::Load(st.b_normal[1] + p),
           bn2 = simd::Load(st.b_normal[2] + p);
        VV bdep = simd::Load(st.b_depth + p), balpha = simd::Load(st.b_alpha + p),
           bdist = simd::Load(st.b_dist + p);
        // dL/dalpha, before the factor T_i.
        VV da = (col0 - bc0) * dc0 + (col1 - bc1) * dc1 + (col2 - bc2) * dc2;
        da += (zs - bdep) * ddep;
        da += (S(1) - balpha) * simd::Load(st.dalpha + p);
        da += (n0 - bn0) * dn0 + (n1 - bn1) * dn1 + (n2 - bn2) * dn2;
        VV bs0 = zero, bs1 = zero, bs2 = zero, bs3 = zero;
        if (sem_alpha) {
          bs0 = simd::Load(st.b_sem[0] + p), bs1 = simd::Load(st.b_sem[1] + p);
          bs2 = simd::Load(st.b_sem[2] + p), bs3 = simd::Load(st.b_sem[3] + p);
          da += (s0 - bs0) * ds0 + (s1 - bs1) * ds1 + (s2 - bs2) * ds2 + (s3 - bs3) * ds3;
        }
        const VV gw = (m * m * final_a + simd::Load(st.m2 + p) - S(2) * m * m1) * ddist;
        da += gw - bdist;
        da = da * t_i - simd::Load(st.final_t + p) * inv_oma * simd::Load(st.bg_dot + p);
        // Depth of the intersection: expected depth, median, distortion.
        VV dz = w * ddep + ((fidxv == simd::Load(st.median + p)) ? simd::Load(st.dmedian + p) : zero);
        dz += S(2) * w * (m * final_a - m1) * ddist * dm_scale * (inv_z * inv_z);
        const VV dgauss = clamped ? zero : opacity * da;
        const VV d_opacity = clamped ? zero : gauss * da;
        const VV dg_rho = -dgauss * gauss;
        // z = tw2 + share (z_hit - tw2): dz/dz_hit = share; a clamped share = radius / |(u, v)| adds
        // -share (z_hit - tw2) (u, v) / |(u, v)|^2 to dz/d(u, v).
        const VV dz_uv = dz * depth.share;
        VV dz_du = dz_uv * tw0, dz_dv = dz_uv * tw1;
        if (simd::Any<S>(depth.clamped)) {  // the division only where some lane needs it
          const VV kappa = depth.clamped ? (z_hit - tw2) / rho3 : zero;
          dz_du = depth.clamped ? dz_uv * (tw0 - kappa * u) : dz_du;
          dz_dv = depth.clamped ? dz_uv * (tw1 - kappa * v) : dz_dv;
        }
        const VV du = dz_du + (use_2d ? zero : dg_rho * u);
        const VV dv = dz_dv + (use_2d ? zero : dg_rho * v);
        const VV dcx = use_2d ? dg_rho * S(kFilterInvSquare) * dx : zero;
        const VV dcy = use_2d ? dg_rho * (S(kFilterInvSquare) * dy) : zero;
        const VV dpx = du * inv, dpy = dv * inv, dpz = -(u * du + v * dv) * inv;
        const VV k0 = x * tw0 - tu0, k1 = x * tw1 - tu1, k2 = x * tw2 - tu2;
        // dk = l x dp, dl = dp x k.
        const VV dk0 = l1 * dpz - l2 * dpy, dk1 = l2 * dpx - l0 * dpz, dk2 = l0 * dpy - l1 * dpx;
        const VV dl0 = dpy * k2 - dpz * k1, dl1 = dpz * k0 - dpx * k2, dl2 = dpx * k1 - dpy * k0;
        a_tu0 -= valid ? dk0 : zero;
        a_tu1 -= valid ? dk1 : zero;
        a_tu2 -= valid ? dk2 : zero;
        a_tv0 -= valid ? dl0 : zero;
        a_tv1 -= valid ? dl1 : zero;
        a_tv2 -= valid ? dl2 : zero;
        a_tw0 += valid ? x * dk0 + y * dl0 + dz_uv * u : zero;
        a_tw1 += valid ? x * dk1 + y * dl1 + dz_uv * v : zero;
        a_tw2 += valid ? x * dk2 + y * dl2 + dz : zero;
        a_cx += valid ? dcx : zero;
        a_cy += valid ? dcy : zero;
        a_gu -= (valid & ~use_2d) ? dk2 : zero;
        a_gv -= (valid & ~use_2d) ? dl2 : zero;
        a_o += valid ? d_opacity : zero;
        a_c0 += w * dc0;
        a_c1 += w * dc1;
        a_c2 += w * dc2;
        a_n0 += w * dn0;
        a_n1 += w * dn1;
        a_n2 += w * dn2;
        a_s0 += w * ds0;
        a_s1 += w * ds1;
        a_s2 += w * ds2;
        a_s3 += w * ds3;
        // Move the "behind" accumulators in front of this surfel (a = 0 leaves them unchanged).
        simd::Store(st.b_color[0] + p, a * col0 + one_minus_a * bc0);
        simd::Store(st.b_color[1] + p, a * col1 + one_minus_a * bc1);
        simd::Store(st.b_color[2] + p, a * col2 + one_minus_a * bc2);
        simd::Store(st.b_normal[0] + p, a * n0 + one_minus_a * bn0);
        simd::Store(st.b_normal[1] + p, a * n1 + one_minus_a * bn1);
        simd::Store(st.b_normal[2] + p, a * n2 + one_minus_a * bn2);
        if (sem_alpha) {
          simd::Store(st.b_sem[0] + p, a * s0 + one_minus_a * bs0);
          simd::Store(st.b_sem[1] + p, a * s1 + one_minus_a * bs1);
          simd::Store(st.b_sem[2] + p, a * s2 + one_minus_a * bs2);
          simd::Store(st.b_sem[3] + p, a * s3 + one_minus_a * bs3);
        }
        simd::Store(st.b_depth + p, a * zs + one_minus_a * bdep);
        simd::Store(st.b_alpha + p, a + one_minus_a * balpha);
        simd::Store(st.b_dist + p, (valid ? gw : zero) * a + one_minus_a * bdist);
        simd::Store(st.t + p, valid ? t_i : t_now);
      }
    }
    evals += int64_t(c1 - c0 + 1) * (r1 - r0 + 1);
    const VV* vecs[SplatGrad::kSize] = {&a_tu0, &a_tu1, &a_tu2, &a_tv0, &a_tv1, &a_tv2, &a_tw0, &a_tw1,
                                        &a_tw2, &a_cx,  &a_cy,  &a_n0,  &a_n1,  &a_n2,  &a_o,   &a_c0,
                                        &a_c1,  &a_c2,  &a_s0,  &a_s1,  &a_s2,  &a_s3,  &a_gu,  &a_gv};
    S vals[SplatGrad::kSize];
    for (int k = 0; k < SplatGrad::kSize; ++k) vals[k] = simd::Sum<S>(*vecs[k]);
    for (int k = 0; k < SplatGrad::kSize; ++k) dst[k] = vals[k];
  }
  return evals;
}

}  // namespace ATLASGS_RASTER_ISA
}  // namespace atlasgs::raster_kernels
