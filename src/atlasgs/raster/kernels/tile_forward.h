// Forward blending of one 16x16 tile (building-blocks A4), front to back over the tile's
// depth-sorted list. The pixel loop runs over the columns of the splat's support inside the tile
// and is written branch-free (masks and selects) so that it vectorises; every skip test of the
// reference is kept, in the same order.
#pragma once

#include <algorithm>

#include "atlasgs/raster/kernels/fast_math.h"
#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/raster/kernels/low_pass_depth.h"
#include "atlasgs/raster/kernels/simd.h"

namespace atlasgs::raster_kernels {

// Per-pixel state saved for the backward (the reference's final_T and n_contrib planes), [H, W].
template <typename S>
struct PixelState {
  S* final_t = nullptr;      // T after the last blended surfel
  S* m1 = nullptr;           // sum w m  (m: distortion depth mapping)
  S* m2 = nullptr;           // sum w m^2
  int32_t* last = nullptr;   // 1 + position in the tile list of the last blended surfel (0: none)
  int32_t* median = nullptr; // position in the tile list of the median surfel (-1: none)
};

// The per-pixel planes of the tile scratch are kTilePixels long plus a pad: unpadded, every fourth
// plane starts a multiple of 4 KiB after the first, and the loads of one plane wait on the stores
// to another (4K aliasing; 3-6 % of the forward on the raster benchmark).
inline constexpr int kPlanePixels = kTilePixels + 16;

// Per-thread scratch for one tile; lives outside the pixel loops.
template <typename S>
struct alignas(64) ForwardTileScratch {
  S t[kPlanePixels], done[kPlanePixels];
  S color[3][kPlanePixels], depth[kPlanePixels], normal[3][kPlanePixels], sem[kNumSemantics][kPlanePixels];
  S m1[kPlanePixels], m2[kPlanePixels], dist[kPlanePixels];
  S median_depth[kPlanePixels], median_index[kPlanePixels], last[kPlanePixels];
};

inline namespace ATLASGS_RASTER_ISA {

template <typename S>
int64_t ForwardTile(const Splat<S>* splats, const int32_t* list, int count, int tile_x, int tile_y,
                    const CameraParams<S>& cam, const KernelOptions& opt,
                    ForwardTileScratch<S>& st, const ImageOutputs<S>& out,
                    const PixelState<S>& state) {
  const int ox = tile_x * kTileSize, oy = tile_y * kTileSize;
  const int tw_px = std::min(kTileSize, cam.width - ox), th_px = std::min(kTileSize, cam.height - oy);
  for (int p = 0; p < kTilePixels; ++p) {
    const int r = p / kTileSize, c = p % kTileSize;
    st.t[p] = 1;
    st.done[p] = (r < th_px && c < tw_px) ? S(0) : S(1);
    for (int k = 0; k < 3; ++k) st.color[k][p] = st.normal[k][p] = 0;
    for (int k = 0; k < kNumSemantics; ++k) st.sem[k][p] = 0;
    st.depth[p] = st.m1[p] = st.m2[p] = st.dist[p] = st.median_depth[p] = st.last[p] = 0;
    st.median_index[p] = -1;
  }
  const S near = S(opt.near_plane), far = S(opt.far_plane);
  const S m_scale = far / (far - near);
  const S alpha_max = S(opt.alpha_max), alpha_min = S(opt.alpha_min);
  const S t_min = S(opt.min_transmittance);
  const bool low_pass = opt.low_pass_filter;
  const LowPassDepth depth_mode = opt.low_pass_depth;
  const S depth_radius = S(LowPassDepthRadius(opt.alpha_min));
  using VV = simd::V<S>;
  using MV = simd::M<S>;
  constexpr int kLanes = simd::kLanes;
  const VV lane_offset = simd::Iota<S>() + S(0.5);
  const MV lane_index = simd::IotaMask<S>();
  const VV one = simd::Splat(S(1)), zero = simd::Splat(S(0)), alpha_maxv = simd::Splat(alpha_max);
  int64_t evals = 0;
  for (int idx = 0; idx < count; ++idx) {
    const Splat<S>& g = splats[list[idx]];
    if (idx + 2 < count) __builtin_prefetch(&splats[list[idx + 2]]);  // hides the gather latency
    const int c0 = std::max(g.x0 - ox, 0), c1 = std::min(g.x1 - ox, tw_px - 1);
    const int r0 = std::max(g.y0 - oy, 0), r1 = std::min(g.y1 - oy, th_px - 1);
    const VV fidxv = simd::Splat(S(idx));
    const S tu0 = g.tu[0], tu1 = g.tu[1], tu2 = g.tu[2];
    const S tw0 = g.tw[0], tw1 = g.tw[1], tw2 = g.tw[2];
    const S gcx = g.center[0], gcy = g.center[1], opacity = g.opacity;
    const int origin_x = g.origin_x;
    const S col0 = g.color[0], col1 = g.color[1], col2 = g.color[2];
    const S n0 = g.normal[0], n1 = g.normal[1], n2 = g.normal[2];
    const S s0 = g.semantics[0], s1 = g.semantics[1], s2 = g.semantics[2], s3 = g.semantics[3];
    for (int r = r0; r <= r1; ++r) {
      const S y = S(oy + r - g.origin_y) + S(0.5);  // relative to the splat origin
      // p = k x l with k = x tw - tu, l = y tw - tv is affine in x: p = x (tw x l) - (tu x l).
      const S l[3] = {y * g.tw[0] - g.tv[0], y * g.tw[1] - g.tv[1], y * g.tw[2] - g.tv[2]};
      const S ax = tw1 * l[2] - tw2 * l[1], ay = tw2 * l[0] - tw0 * l[2], az = tw0 * l[1] - tw1 * l[0];
      const S bx = tu1 * l[2] - tu2 * l[1], by = tu2 * l[0] - tu0 * l[2], bz = tu0 * l[1] - tu1 * l[0];
      const S dy = gcy - y;
      const S dy_sq = dy * dy;
      // Half rows (8 pixels) that intersect the support columns [c0, c1].
      for (int h = c0 / kLanes; h <= c1 / kLanes; ++h) {
        const int cbase = h * kLanes;
        const int p = r * kTileSize + cbase;
        const MV cols = lane_index + cbase;
        const VV done = simd::Load(st.done + p);
        const MV in_range = (cols >= c0) & (cols <= c1) & (done == S(0));
        if (!simd::Any<S>(in_range)) continue;  // outside the support or finished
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
        const VV z = LowPassDepthOf<S>(depth_mode, use_2d, z_hit, rho3, tw2, depth_radius).z;
        const VV gauss = simd::Exp(S(-0.5) * rho);
        VV alpha = opacity * gauss;
        alpha = alpha > alpha_max ? alpha_maxv : alpha;
        const VV t_cur = simd::Load(st.t + p);
        const VV t_test = t_cur * (S(1) - alpha);
        MV valid = in_range & pz_ok & (z >= near) & (alpha >= alpha_min);
        const MV stop = valid & (t_test < t_min);
        valid = valid & ~stop;
        if (!simd::Any<S>(valid | stop)) continue;
        simd::Store(st.done + p, stop ? one : done);
        const VV w = valid ? alpha * t_cur : zero;
        const VV zs = valid ? z : one;
        const VV m = m_scale * (S(1) - near * (S(1) / zs));
        const VV a_prev = S(1) - t_cur;
        const VV m1 = simd::Load(st.m1 + p), m2 = simd::Load(st.m2 + p);
        simd::Store(st.dist + p, simd::Load(st.dist + p) + w * (m * m * a_prev + m2 - S(2) * m * m1));
        simd::Store(st.m1 + p, m1 + w * m);
        simd::Store(st.m2 + p, m2 + w * m * m);
        simd::Store(st.depth + p, simd::Load(st.depth + p) + w * zs);
        simd::Store(st.color[0] + p, simd::Load(st.color[0] + p) + w * col0);
        simd::Store(st.color[1] + p, simd::Load(st.color[1] + p) + w * col1);
        simd::Store(st.color[2] + p, simd::Load(st.color[2] + p) + w * col2);
        simd::Store(st.normal[0] + p, simd::Load(st.normal[0] + p) + w * n0);
        simd::Store(st.normal[1] + p, simd::Load(st.normal[1] + p) + w * n1);
        simd::Store(st.normal[2] + p, simd::Load(st.normal[2] + p) + w * n2);
        simd::Store(st.sem[0] + p, simd::Load(st.sem[0] + p) + w * s0);
        simd::Store(st.sem[1] + p, simd::Load(st.sem[1] + p) + w * s1);
        simd::Store(st.sem[2] + p, simd::Load(st.sem[2] + p) + w * s2);
        simd::Store(st.sem[3] + p, simd::Load(st.sem[3] + p) + w * s3);
        const MV is_median = valid & (t_cur > S(0.5));
        simd::Store(st.median_depth + p, is_median ? zs : simd::Load(st.median_depth + p));
        simd::Store(st.median_index + p, is_median ? fidxv : simd::Load(st.median_index + p));
        simd::Store(st.last + p, valid ? fidxv + S(1) : simd::Load(st.last + p));
        simd::Store(st.t + p, valid ? t_test : t_cur);
      }
    }
    evals += int64_t(std::max(0, c1 - c0 + 1)) * std::max(0, r1 - r0 + 1);
    if ((idx & 15) == 15) {
      S done_sum = 0;
      for (int p = 0; p < kTilePixels; ++p) done_sum += st.done[p];
      if (done_sum == S(kTilePixels)) break;
    }
  }
  for (int r = 0; r < th_px; ++r) {
    for (int c = 0; c < tw_px; ++c) {
      const int p = r * kTileSize + c;
      const int64_t pix = int64_t(oy + r) * cam.width + (ox + c);
      for (int k = 0; k < 3; ++k) {
        out.color[3 * pix + k] = st.color[k][p] + st.t[p] * cam.background[k];
        out.normal[3 * pix + k] = st.normal[k][p];
      }
      for (int k = 0; k < kNumSemantics; ++k) out.semantics[kNumSemantics * pix + k] = st.sem[k][p];
      out.depth_sum[pix] = st.depth[p];
      out.alpha[pix] = S(1) - st.t[p];
      out.median_depth[pix] = st.median_depth[p];
      out.distortion[pix] = st.dist[p];
      state.final_t[pix] = st.t[p];
      state.m1[pix] = st.m1[p];
      state.m2[pix] = st.m2[p];
      state.last[pix] = static_cast<int32_t>(st.last[p]);
      state.median[pix] = static_cast<int32_t>(st.median_index[p]);
    }
  }
  return evals;
}

}  // namespace ATLASGS_RASTER_ISA
}  // namespace atlasgs::raster_kernels
