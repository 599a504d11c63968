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
#include "atlasgs/raster/kernels/simd_pair.h"
#include "atlasgs/raster/kernels/support_blocks.h"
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
  // normalised by the transmittance in front of it): of the distortion, and of the blended
  // channels as their dot product with the pixel's channel gradients (b_dot, see BackwardTile).
  S t[kPlanePixels], b_dot[kPlanePixels], b_dist[kPlanePixels];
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
  for (int p = 0; p < kPlanePixels; ++p) {  // the pad too (its rows are >= 16: outside)
    const int r = PlaneRow(p), c = PlaneCol(p);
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
    st.b_dot[p] = st.b_dist[p] = 0;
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
  const bool has_distortion = grads.distortion != nullptr, has_median = grads.median_depth != nullptr;
  using VV = simd::V<S>;
  using PV = simd::Pair<S>;
  using PM = simd::MaskPair<S>;
  const PV one = simd::Splat2(S(1)), zero = simd::Splat2(S(0)), alpha_maxv = simd::Splat2(alpha_max);
  // Both blocks' lanes added into one accumulator (half the registers of a pair).
  auto accumulate = [](VV& acc, const PV& v) { acc += v.a + v.b; };
  int64_t evals = 0;
  for (int idx = max_last - 1; idx >= 0; --idx) {
    const int32_t splat_index = list[idx];
    const Splat<S>& g = splats[splat_index];
    if (idx >= 2) {  // hides the gather latency; a splat spans two or three cache lines
      const char* ahead = reinterpret_cast<const char*>(&splats[list[idx - 2]]);
      __builtin_prefetch(ahead);
      __builtin_prefetch(ahead + 64);
      __builtin_prefetch(ahead + sizeof(Splat<S>) - 1);
    }
    const int c0 = std::max(g.x0 - ox, 0), c1 = std::min(g.x1 - ox, tw_px - 1);
    const int r0 = std::max(g.y0 - oy, 0), r1 = std::min(g.y1 - oy, th_px - 1);
    S* dst = acc + int64_t(idx) * SplatGrad::kSize;
    if (c0 > c1 || r0 > r1) {
      std::fill(dst, dst + SplatGrad::kSize, S(0));
      continue;
    }
    const PV fidxv = simd::Splat2(S(idx));
    const SplatPlane<S> plane(g);
    const S tu0 = g.tu[0], tu1 = g.tu[1];
    const S tv0 = g.tv[0], tv1 = g.tv[1];
    const S tw0 = g.tw[0], tw1 = g.tw[1], tw2 = g.tw[2];
    const S opacity = g.opacity;
    const S col0 = g.color[0], col1 = g.color[1], col2 = g.color[2];
    const S n0 = g.normal[0], n1 = g.normal[1], n2 = g.normal[2];
    const S s0 = g.semantics[0], s1 = g.semantics[1], s2 = g.semantics[2], s3 = g.semantics[3];
    // dL/dp summed over the pixels, and weighted by x and by y: p = x a + y b + c (SplatPlane)
    // turns them into dL/d(a, b, c) and those into dL/d(tu, tv, tw) once per splat, instead of
    // two cross products per pixel.
    const VV vzero = simd::Splat(S(0));
    VV sum_dp[3] = {vzero, vzero, vzero}, sum_xdp[3] = {vzero, vzero, vzero}, sum_ydp[3] = {vzero, vzero, vzero};
    VV a_zu = vzero, a_zv = vzero, a_z = vzero, a_cx = vzero, a_cy = vzero, a_n0 = vzero, a_n1 = vzero,
       a_n2 = vzero, a_o = vzero, a_c0 = vzero, a_c1 = vzero, a_c2 = vzero, a_s0 = vzero, a_s1 = vzero,
       a_s2 = vzero, a_s3 = vzero, a_gu = vzero, a_gv = vzero;
    SupportBlocks blocks(c0, c1, r0, r1);
    const SupportLanes<S> support(ox, oy, g.origin_x, g.origin_y, c0, c1, r0, r1);
    while (!blocks.Done()) {
      const BlockPair at = blocks.NextPair();
      const BlockLanes<S> lanes = support.Of(at);
      const PV& x = lanes.x;
      const PV& y = lanes.y;
      const int pa = at.pa, pb = at.pb;
      auto load = [pa, pb](const S* plane_base) { return simd::Load2(plane_base + pa, plane_base + pb); };
      auto store = [pa, pb](S* plane_base, const PV& v) { simd::Store2(plane_base + pa, plane_base + pb, v); };
      const PM in_range = lanes.in_support & (fidxv < load(st.last));
      if (!simd::Any(in_range)) continue;
      const PlaneHit<S> hit = HitPlane<S>(g, plane, lanes, low_pass);
      const PV &inv = hit.inv, &u = hit.u, &v = hit.v, &rho3 = hit.rho3, &dx = hit.dx, &dy = hit.dy;
      const PV &rho = hit.rho, &z_hit = hit.z_hit;
      const PM &pz_ok = hit.pz_ok, &use_2d = hit.use_2d;
      const LowPassDepthLanes<S> depth = LowPassDepthOf<S>(depth_mode, use_2d, z_hit, rho3, tw2, depth_radius);
      const PV z = depth.z;
      const PV gauss = simd::Exp(S(-0.5) * rho);
      const PV alpha_raw = opacity * gauss;
      const PM clamped = alpha_raw > alpha_max;
      const PV alpha = simd::Select(clamped, alpha_maxv, alpha_raw);
      const PM valid = in_range & pz_ok & (z >= near) & (alpha >= alpha_min);
      if (!simd::Any(valid)) continue;
      const PV a = simd::Select(valid, alpha, zero);
      const PV one_minus_a = S(1) - a;
      const PV t_now = load(st.t);
      const PV inv_oma = S(1) / one_minus_a;
      const PV t_i = t_now * inv_oma;  // T before this surfel
      const PV w = a * t_i;
      const PV zs = simd::Select(valid, z, one);
      store(st.t, simd::Select(valid, t_i, t_now));
      // dL/dalpha (before the factor T_i) of the blended channels k (colour, normal, semantics
      // unless detached, depth, alpha) is sum_k (value_k - behind_k) dk = V - B with V = sum_k
      // value_k dk and B = sum_k behind_k dk. Each behind_k moves in front of this surfel as
      // a value_k + (1 - a) behind_k (a = 0 leaves it unchanged), so B does as a V + (1 - a) B: one
      // plane instead of one per channel (the same sums, reassociated).
      const PV dc0 = load(st.dcolor[0]), dc1 = load(st.dcolor[1]), dc2 = load(st.dcolor[2]);
      const PV dn0 = load(st.dnormal[0]), dn1 = load(st.dnormal[1]), dn2 = load(st.dnormal[2]);
      const PV ds0 = load(st.dsem[0]), ds1 = load(st.dsem[1]), ds2 = load(st.dsem[2]), ds3 = load(st.dsem[3]);
      const PV ddep = load(st.ddepth);
      PV value_dot = col0 * dc0 + col1 * dc1 + col2 * dc2 + (n0 * dn0 + n1 * dn1 + n2 * dn2) + zs * ddep +
                     load(st.dalpha);
      if (sem_alpha) value_dot += s0 * ds0 + s1 * ds1 + s2 * ds2 + s3 * ds3;
      const PV behind_dot = load(st.b_dot);
      PV da = value_dot - behind_dot;
      store(st.b_dot, a * value_dot + one_minus_a * behind_dot);
      accumulate(a_c0, w * dc0);
      accumulate(a_c1, w * dc1);
      accumulate(a_c2, w * dc2);
      accumulate(a_n0, w * dn0);
      accumulate(a_n1, w * dn1);
      accumulate(a_n2, w * dn2);
      accumulate(a_s0, w * ds0);
      accumulate(a_s1, w * ds1);
      accumulate(a_s2, w * ds2);
      accumulate(a_s3, w * ds3);
      // The distortion and the median depth, where they have a gradient (without one their terms
      // are zeros).
      PV dz_dist = zero;
      if (has_distortion) {
        const PV inv_z = S(1) / zs;
        const PV m = m_scale * (S(1) - near * inv_z);
        const PV final_a = load(st.final_a), m1 = load(st.m1), ddist = load(st.ddist), bdist = load(st.b_dist);
        const PV gw = (m * m * final_a + load(st.m2) - S(2) * m * m1) * ddist;
        da += gw - bdist;
        store(st.b_dist, simd::Select(valid, gw, zero) * a + one_minus_a * bdist);
        dz_dist = S(2) * w * (m * final_a - m1) * ddist * dm_scale * (inv_z * inv_z);
      }
      da = da * t_i - load(st.final_t) * inv_oma * load(st.bg_dot);
      // Depth of the intersection: expected depth, median, distortion.
      PV dz = w * ddep;
      if (has_median) dz += simd::Select(fidxv == load(st.median), load(st.dmedian), zero);
      if (has_distortion) dz += dz_dist;
      dz = simd::Select(valid, dz, zero);
      const PV dgauss = simd::Select(clamped, zero, opacity * da);
      const PV d_opacity = simd::Select(clamped, zero, gauss * da);
      const PV dg_rho = -dgauss * gauss;
      // z = tw2 + share (z_hit - tw2): dz/dz_hit = share; a clamped share = radius / |(u, v)| adds
      // -share (z_hit - tw2) (u, v) / |(u, v)|^2 to dz/d(u, v).
      const PV dz_uv = dz * depth.share;
      PV dz_du = dz_uv * tw0, dz_dv = dz_uv * tw1;
      if (simd::Any(depth.clamped)) {  // the division only where some lane needs it
        const PV kappa = simd::Select(depth.clamped, (z_hit - tw2) / rho3, zero);
        dz_du = simd::Select(depth.clamped, dz_uv * (tw0 - kappa * u), dz_du);
        dz_dv = simd::Select(depth.clamped, dz_uv * (tw1 - kappa * v), dz_dv);
      }
      const PV du = dz_du + simd::Select(use_2d, zero, dg_rho * u);
      const PV dv = dz_dv + simd::Select(use_2d, zero, dg_rho * v);
      const PV dpx = simd::Select(valid, du * inv, zero), dpy = simd::Select(valid, dv * inv, zero);
      const PV dpz = simd::Select(valid, -(u * du + v * dv) * inv, zero);
      accumulate(sum_dp[0], dpx);
      accumulate(sum_dp[1], dpy);
      accumulate(sum_dp[2], dpz);
      accumulate(sum_xdp[0], x * dpx);
      accumulate(sum_xdp[1], x * dpy);
      accumulate(sum_xdp[2], x * dpz);
      accumulate(sum_ydp[0], y * dpx);
      accumulate(sum_ydp[1], y * dpy);
      accumulate(sum_ydp[2], y * dpz);
      accumulate(a_zu, dz_uv * u);
      accumulate(a_zv, dz_uv * v);
      accumulate(a_z, dz);
      // The densification statistic: -(dk_2, dl_2) of the 3D branch, with dk = l x dp, dl = dp x k.
      const PV l0 = y * tw0 - tv0, l1 = y * tw1 - tv1, k0 = x * tw0 - tu0, k1 = x * tw1 - tu1;
      accumulate(a_gu, simd::Select(use_2d, zero, l1 * dpx - l0 * dpy));
      accumulate(a_gv, simd::Select(use_2d, zero, dpy * k0 - dpx * k1));
      accumulate(a_cx, simd::Select(valid & use_2d, dg_rho * S(kFilterInvSquare) * dx, zero));
      accumulate(a_cy, simd::Select(valid & use_2d, dg_rho * (S(kFilterInvSquare) * dy), zero));
      accumulate(a_o, simd::Select(valid, d_opacity, zero));
    }
    evals += int64_t(c1 - c0 + 1) * (r1 - r0 + 1);
    // All lane sums at once, eight accumulators per add tree; rest follows SplatGrad's layout
    // from kCenter on.
    const VV* const sums_of[32] = {&sum_dp[0], &sum_dp[1], &sum_dp[2], &sum_xdp[0], &sum_xdp[1], &sum_xdp[2],
                                   &sum_ydp[0], &sum_ydp[1], &sum_ydp[2], &a_zu, &a_zv, &a_z,
                                   &a_cx, &a_cy, &a_n0, &a_n1, &a_n2, &a_o, &a_c0, &a_c1,
                                   &a_c2, &a_s0, &a_s1, &a_s2, &a_s3, &a_gu, &a_gv,
                                   &vzero, &vzero, &vzero, &vzero, &vzero};
    alignas(64) S total[32];
    for (int k = 0; k < 32; k += simd::kLanes) simd::Store(total + k, simd::SumEach<S>(sums_of + k));
    const S* const dp = total;
    const S* const xdp = total + 3;
    const S* const ydp = total + 6;
    const S* const dz_tw = total + 9;
    const S* const rest = total + 12;
    // a = tv x tw, b = tw x tu, c = tu x tv with dL/da = sum x dp, dL/db = sum y dp, dL/dc = sum dp;
    // for q = e x f: dL/de = f x dL/dq, dL/df = dL/dq x e.
    S d_tu[3], d_tv[3], d_tw[3], t0[3], t1[3];
    Cross(ydp, g.tw, t0);
    Cross(g.tv, dp, t1);
    for (int k = 0; k < 3; ++k) d_tu[k] = t0[k] + t1[k];
    Cross(g.tw, xdp, t0);
    Cross(dp, g.tu, t1);
    for (int k = 0; k < 3; ++k) d_tv[k] = t0[k] + t1[k];
    Cross(xdp, g.tv, t0);
    Cross(g.tu, ydp, t1);
    for (int k = 0; k < 3; ++k) d_tw[k] = t0[k] + t1[k] + dz_tw[k];
    for (int k = 0; k < 3; ++k) {
      dst[SplatGrad::kTu + k] = d_tu[k];
      dst[SplatGrad::kTv + k] = d_tv[k];
      dst[SplatGrad::kTw + k] = d_tw[k];
    }
    static_assert(SplatGrad::kCenter == 9 && SplatGrad::kGrowth == 22 && SplatGrad::kSize == 24,
                  "rest follows SplatGrad's layout from kCenter on");
    std::copy(rest, rest + (SplatGrad::kSize - SplatGrad::kCenter), dst + SplatGrad::kCenter);
  }
  return evals;
}

}  // namespace ATLASGS_RASTER_ISA
}  // namespace atlasgs::raster_kernels
