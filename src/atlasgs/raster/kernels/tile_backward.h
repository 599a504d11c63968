// Backward of one tile (building-blocks A7.1-A7.2): back to front over the same depth-sorted
// list, re-using the forward's per-pixel state (final T, M1, M2, last and median contributor), no
// re-sorting. T is recovered by division, as in the reference. The gradient of each splat is
// reduced over the tile's pixels in registers and added once per (tile, splat) to the calling
// thread's buffer (no atomics).
//
// Exactness (differences from the reference backward): the alpha clamp has zero gradient where
// it is active; in the low-pass branch the depth z still depends on (u, v), so dL/dz is also
// pushed through the ray-splat intersection (the reference only adds dL/dz (u, v, 1) to Tw).
#pragma once

#include <algorithm>

#include "atlasgs/raster/kernels/fast_math.h"
#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/raster/kernels/tile_forward.h"

namespace atlasgs::raster_kernels {

template <typename S>
struct alignas(64) BackwardTileScratch {
  // Inputs per pixel.
  S dcolor[3][kTilePixels], ddepth[kTilePixels], dalpha[kTilePixels], dnormal[3][kTilePixels];
  S dmedian[kTilePixels], ddist[kTilePixels], dsem[kNumSemantics][kTilePixels];
  S bg_dot[kTilePixels], final_t[kTilePixels], final_a[kTilePixels], m1[kTilePixels], m2[kTilePixels];
  S last[kTilePixels], median[kTilePixels];
  // Running state: T and the "behind" accumulators (value blended behind the current surfel,
  // normalised by the transmittance in front of it).
  S t[kTilePixels], b_color[3][kTilePixels], b_depth[kTilePixels], b_alpha[kTilePixels];
  S b_normal[3][kTilePixels], b_sem[kNumSemantics][kTilePixels], b_dist[kTilePixels];
};

namespace detail {
template <typename S>
inline void LoadPixelGrad(const S* src, int64_t pix, int channels, S* const* dst, int p) {
  for (int k = 0; k < channels; ++k) dst[k][p] = src ? src[channels * pix + k] : S(0);
}
}  // namespace detail

// acc: the calling thread's [num_splats, SplatGrad::kSize] buffer, indexed like `splats`.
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
  const S near = S(opt.near_plane), far = S(opt.far_plane);
  const S m_scale = far / (far - near);
  const S dm_scale = far * near / (far - near);
  const S alpha_max = S(opt.alpha_max), alpha_min = S(opt.alpha_min);
  const bool low_pass = opt.low_pass_filter;
  const bool sem_alpha = !opt.detach_semantics;
  int64_t evals = 0;
  for (int idx = max_last - 1; idx >= 0; --idx) {
    const int32_t splat_index = list[idx];
    const Splat<S>& g = splats[splat_index];
    const int c0 = std::max(g.x0 - ox, 0), c1 = std::min(g.x1 - ox, tw_px - 1);
    const int r0 = std::max(g.y0 - oy, 0), r1 = std::min(g.y1 - oy, th_px - 1);
    if (c0 > c1 || r0 > r1) continue;
    const S fidx = S(idx);
    const S tu0 = g.tu[0], tu1 = g.tu[1], tu2 = g.tu[2];
    const S tw0 = g.tw[0], tw1 = g.tw[1], tw2 = g.tw[2];
    const S gcx = g.center[0], gcy = g.center[1], opacity = g.opacity;
    const int origin_x = g.origin_x;
    const S col0 = g.color[0], col1 = g.color[1], col2 = g.color[2];
    const S n0 = g.normal[0], n1 = g.normal[1], n2 = g.normal[2];
    const S s0 = g.semantics[0], s1 = g.semantics[1], s2 = g.semantics[2], s3 = g.semantics[3];
    S a_tu0 = 0, a_tu1 = 0, a_tu2 = 0, a_tv0 = 0, a_tv1 = 0, a_tv2 = 0, a_tw0 = 0, a_tw1 = 0,
      a_tw2 = 0, a_cx = 0, a_cy = 0, a_n0 = 0, a_n1 = 0, a_n2 = 0, a_o = 0, a_c0 = 0, a_c1 = 0,
      a_c2 = 0, a_s0 = 0, a_s1 = 0, a_s2 = 0, a_s3 = 0, a_gu = 0, a_gv = 0;
    for (int r = r0; r <= r1; ++r) {
      const S y = S(oy + r - g.origin_y) + S(0.5);  // relative to the splat origin
      const S l0 = y * g.tw[0] - g.tv[0], l1 = y * g.tw[1] - g.tv[1], l2 = y * g.tw[2] - g.tv[2];
      const S ax = tw1 * l2 - tw2 * l1, ay = tw2 * l0 - tw0 * l2, az = tw0 * l1 - tw1 * l0;
      const S bx = tu1 * l2 - tu2 * l1, by = tu2 * l0 - tu0 * l2, bz = tu0 * l1 - tu1 * l0;
      const S dy = gcy - y;
      const int base = r * kTileSize;
#pragma omp simd reduction(+ : a_tu0, a_tu1, a_tu2, a_tv0, a_tv1, a_tv2, a_tw0, a_tw1, a_tw2, \
                               a_cx, a_cy, a_n0, a_n1, a_n2, a_o, a_c0, a_c1, a_c2, a_s0, a_s1, \
                               a_s2, a_s3, a_gu, a_gv)
      for (int c = c0; c <= c1; ++c) {
        const int p = base + c;
        const S x = S(ox + c - origin_x) + S(0.5);
        const S pxh = x * ax - bx, pyh = x * ay - by, pzh = x * az - bz;
        const bool pz_ok = pzh != 0;
        const S inv = S(1) / (pz_ok ? pzh : S(1));
        const S u = pxh * inv, v = pyh * inv;
        const S rho3 = u * u + v * v;
        const S dx = gcx - x;
        const S rho2 = S(kFilterInvSquare) * (dx * dx + dy * dy);
        const bool use_2d = low_pass && rho2 < rho3;
        const S rho = use_2d ? rho2 : rho3;
        const S z = u * tw0 + v * tw1 + tw2;
        const S gauss = KernelExp(S(-0.5) * rho);
        const S alpha_raw = opacity * gauss;
        const bool clamped = alpha_raw > alpha_max;
        const S alpha = clamped ? alpha_max : alpha_raw;
        const bool valid = fidx < st.last[p] && pz_ok && z >= near && alpha >= alpha_min;
        const S a = valid ? alpha : S(0);
        const S one_minus_a = S(1) - a;
        const S t_i = st.t[p] / one_minus_a;  // T before this surfel
        const S w = a * t_i;
        const S zs = valid ? z : S(1);
        const S m = m_scale * (S(1) - near / zs);
        // dL/dalpha, before the factor T_i.
        S da = (col0 - st.b_color[0][p]) * st.dcolor[0][p] + (col1 - st.b_color[1][p]) * st.dcolor[1][p] +
               (col2 - st.b_color[2][p]) * st.dcolor[2][p];
        da += (zs - st.b_depth[p]) * st.ddepth[p];
        da += (S(1) - st.b_alpha[p]) * st.dalpha[p];
        da += (n0 - st.b_normal[0][p]) * st.dnormal[0][p] + (n1 - st.b_normal[1][p]) * st.dnormal[1][p] +
              (n2 - st.b_normal[2][p]) * st.dnormal[2][p];
        const S sem_da = (s0 - st.b_sem[0][p]) * st.dsem[0][p] + (s1 - st.b_sem[1][p]) * st.dsem[1][p] +
                         (s2 - st.b_sem[2][p]) * st.dsem[2][p] + (s3 - st.b_sem[3][p]) * st.dsem[3][p];
        da += sem_alpha ? sem_da : S(0);
        const S gw = (m * m * st.final_a[p] + st.m2[p] - S(2) * m * st.m1[p]) * st.ddist[p];
        da += gw - st.b_dist[p];
        da = da * t_i - st.final_t[p] / one_minus_a * st.bg_dot[p];
        // Depth of the intersection: expected depth, median, distortion.
        S dz = w * st.ddepth[p] + (fidx == st.median[p] ? st.dmedian[p] : S(0));
        dz += S(2) * w * (m * st.final_a[p] - st.m1[p]) * st.ddist[p] * dm_scale / (zs * zs);
        const S dgauss = clamped ? S(0) : opacity * da;
        const S d_opacity = clamped ? S(0) : gauss * da;
        const S dg_rho = -dgauss * gauss;  // dL/drho * (-2)... times u for du
        S du = dz * tw0 + (use_2d ? S(0) : dg_rho * u);
        S dv = dz * tw1 + (use_2d ? S(0) : dg_rho * v);
        const S dcx = use_2d ? dg_rho * S(kFilterInvSquare) * dx : S(0);
        const S dcy = use_2d ? dg_rho * S(kFilterInvSquare) * dy : S(0);
        const S dpx = du * inv, dpy = dv * inv, dpz = -(u * du + v * dv) * inv;
        const S k0 = x * tw0 - tu0, k1 = x * tw1 - tu1, k2 = x * tw2 - tu2;
        // dk = l x dp, dl = dp x k.
        const S dk0 = l1 * dpz - l2 * dpy, dk1 = l2 * dpx - l0 * dpz, dk2 = l0 * dpy - l1 * dpx;
        const S dl0 = dpy * k2 - dpz * k1, dl1 = dpz * k0 - dpx * k2, dl2 = dpx * k1 - dpy * k0;
        a_tu0 += valid ? -dk0 : S(0);
        a_tu1 += valid ? -dk1 : S(0);
        a_tu2 += valid ? -dk2 : S(0);
        a_tv0 += valid ? -dl0 : S(0);
        a_tv1 += valid ? -dl1 : S(0);
        a_tv2 += valid ? -dl2 : S(0);
        a_tw0 += valid ? x * dk0 + y * dl0 + dz * u : S(0);
        a_tw1 += valid ? x * dk1 + y * dl1 + dz * v : S(0);
        a_tw2 += valid ? x * dk2 + y * dl2 + dz : S(0);
        a_cx += valid ? dcx : S(0);
        a_cy += valid ? dcy : S(0);
        a_gu += (valid && !use_2d) ? -dk2 : S(0);
        a_gv += (valid && !use_2d) ? -dl2 : S(0);
        a_o += valid ? d_opacity : S(0);
        a_c0 += w * st.dcolor[0][p];
        a_c1 += w * st.dcolor[1][p];
        a_c2 += w * st.dcolor[2][p];
        a_n0 += w * st.dnormal[0][p];
        a_n1 += w * st.dnormal[1][p];
        a_n2 += w * st.dnormal[2][p];
        a_s0 += w * st.dsem[0][p];
        a_s1 += w * st.dsem[1][p];
        a_s2 += w * st.dsem[2][p];
        a_s3 += w * st.dsem[3][p];
        // Move the "behind" accumulators in front of this surfel (a = 0 leaves them unchanged).
        st.b_color[0][p] = a * col0 + one_minus_a * st.b_color[0][p];
        st.b_color[1][p] = a * col1 + one_minus_a * st.b_color[1][p];
        st.b_color[2][p] = a * col2 + one_minus_a * st.b_color[2][p];
        st.b_normal[0][p] = a * n0 + one_minus_a * st.b_normal[0][p];
        st.b_normal[1][p] = a * n1 + one_minus_a * st.b_normal[1][p];
        st.b_normal[2][p] = a * n2 + one_minus_a * st.b_normal[2][p];
        st.b_sem[0][p] = a * s0 + one_minus_a * st.b_sem[0][p];
        st.b_sem[1][p] = a * s1 + one_minus_a * st.b_sem[1][p];
        st.b_sem[2][p] = a * s2 + one_minus_a * st.b_sem[2][p];
        st.b_sem[3][p] = a * s3 + one_minus_a * st.b_sem[3][p];
        st.b_depth[p] = a * zs + one_minus_a * st.b_depth[p];
        st.b_alpha[p] = a + one_minus_a * st.b_alpha[p];
        st.b_dist[p] = (valid ? gw : S(0)) * a + one_minus_a * st.b_dist[p];
        st.t[p] = valid ? t_i : st.t[p];
      }
    }
    evals += int64_t(c1 - c0 + 1) * (r1 - r0 + 1);
    S* dst = acc + int64_t(splat_index) * SplatGrad::kSize;
    const S vals[SplatGrad::kSize] = {a_tu0, a_tu1, a_tu2, a_tv0, a_tv1, a_tv2, a_tw0, a_tw1,
                                      a_tw2, a_cx,  a_cy,  a_n0,  a_n1,  a_n2,  a_o,   a_c0,
                                      a_c1,  a_c2,  a_s0,  a_s1,  a_s2,  a_s3,  a_gu,  a_gv};
    for (int k = 0; k < SplatGrad::kSize; ++k) dst[k] += vals[k];
  }
  return evals;
}

}  // namespace atlasgs::raster_kernels
