// Forward blending of one 16x16 tile (building-blocks A4), front to back over the tile's
// depth-sorted list. The pixel loop runs over the 4x2-pixel blocks of the splat's support inside
// the tile, two blocks per step (simd_pair.h, support_blocks.h), and is written branch-free (masks and
// selects) so that it vectorises; every skip test of the reference is kept, in the same order.
#pragma once

#include <algorithm>

#include "atlasgs/raster/kernels/fast_math.h"
#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/raster/kernels/low_pass_depth.h"
#include "atlasgs/raster/kernels/simd_pair.h"
#include "atlasgs/raster/kernels/support_blocks.h"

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
  for (int p = 0; p < kPlanePixels; ++p) {  // the pad too (its rows are >= 16: outside)
    const int r = PlaneRow(p), c = PlaneCol(p);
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
  using PV = simd::Pair<S>;
  using PM = simd::MaskPair<S>;
  constexpr int kLanes = simd::kLanes;
  static_assert(kLanes == kBlockPixels, "a SIMD vector holds one block of SupportBlocks");
  const PV one = simd::Splat2(S(1)), zero = simd::Splat2(S(0)), alpha_maxv = simd::Splat2(alpha_max);
  int64_t evals = 0;
  for (int idx = 0; idx < count; ++idx) {
    const Splat<S>& g = splats[list[idx]];
    if (idx + 2 < count) {  // hides the gather latency; a splat spans two or three cache lines
      const char* ahead = reinterpret_cast<const char*>(&splats[list[idx + 2]]);
      __builtin_prefetch(ahead);
      __builtin_prefetch(ahead + 64);
      __builtin_prefetch(ahead + sizeof(Splat<S>) - 1);
    }
    const int c0 = std::max(g.x0 - ox, 0), c1 = std::min(g.x1 - ox, tw_px - 1);
    const int r0 = std::max(g.y0 - oy, 0), r1 = std::min(g.y1 - oy, th_px - 1);
    if (c0 > c1 || r0 > r1) continue;
    const PV fidxv = simd::Splat2(S(idx));
    const SplatPlane<S> plane(g);
    const S tw2 = g.tw[2], opacity = g.opacity;
    const S col0 = g.color[0], col1 = g.color[1], col2 = g.color[2];
    const S n0 = g.normal[0], n1 = g.normal[1], n2 = g.normal[2];
    const S s0 = g.semantics[0], s1 = g.semantics[1], s2 = g.semantics[2], s3 = g.semantics[3];
    // The support's 4x2-pixel blocks, two at a time; an odd last block is paired with the scratch
    // pad, whose pixels are done. Two passes over them: first each pair's alpha and depth (the
    // long chain of the ray-plane hit, the division and the exp, independent from pair to pair and
    // of the blending state), then the blending (short chains through the tile's planes), so that
    // the long chains of a splat's pairs can overlap. One pass per pair: `bench train`'s raster
    // forward 29.5 instead of 27.5 ms.
    struct PairAlpha {
      PV alpha, z;
      PM valid;  // in the support, not done, and drawn (before the transmittance test)
      int pa, pb;
    };
    PairAlpha pair_alpha[kTileBlocks / 2 + 1];
    int pairs = 0;
    SupportBlocks blocks(c0, c1, r0, r1);
    const SupportLanes<S> support(ox, oy, g.origin_x, g.origin_y, c0, c1, r0, r1);
    while (!blocks.Done()) {
      const BlockPair at = blocks.NextPair();
      const BlockLanes<S> lanes = support.Of(at);
      const PV done = simd::Load2(st.done + at.pa, st.done + at.pb);
      const PM in_range = lanes.in_support & (done == S(0));
      if (!simd::Any(in_range)) continue;  // outside the support or finished
      const PlaneHit<S> hit = HitPlane<S>(g, plane, lanes, low_pass);
      const PV &rho3 = hit.rho3, &rho = hit.rho, &z_hit = hit.z_hit;
      const PM &pz_ok = hit.pz_ok, &use_2d = hit.use_2d;
      const PV z = LowPassDepthOf<S>(depth_mode, use_2d, z_hit, rho3, tw2, depth_radius).z;
      const PV gauss = simd::Exp(S(-0.5) * rho);
      PV alpha = opacity * gauss;
      alpha = simd::Select(alpha > alpha_max, alpha_maxv, alpha);
      pair_alpha[pairs++] = {alpha, z, in_range & pz_ok & (z >= near) & (alpha >= alpha_min), at.pa, at.pb};
    }
    for (int q = 0; q < pairs; ++q) {
      const PV &alpha = pair_alpha[q].alpha, &z = pair_alpha[q].z;
      const int pa = pair_alpha[q].pa, pb = pair_alpha[q].pb;
      const PV done = simd::Load2(st.done + pa, st.done + pb);
      const PV t_cur = simd::Load2(st.t + pa, st.t + pb);
      const PV t_test = t_cur * (S(1) - alpha);
      PM valid = pair_alpha[q].valid;
      const PM stop = valid & (t_test < t_min);
      valid = valid & ~stop;
      if (!simd::Any(valid | stop)) continue;
      auto blend = [&](S* plane_base, const PV& add) {
        simd::Store2(plane_base + pa, plane_base + pb, simd::Load2(plane_base + pa, plane_base + pb) + add);
      };
      simd::Store2(st.done + pa, st.done + pb, simd::Select(stop, one, done));
      const PV w = simd::Select(valid, alpha * t_cur, zero);
      const PV zs = simd::Select(valid, z, one);
      const PV m = m_scale * (S(1) - near * (S(1) / zs));
      const PV a_prev = S(1) - t_cur;
      const PV m1 = simd::Load2(st.m1 + pa, st.m1 + pb), m2 = simd::Load2(st.m2 + pa, st.m2 + pb);
      blend(st.dist, w * (m * m * a_prev + m2 - S(2) * m * m1));
      simd::Store2(st.m1 + pa, st.m1 + pb, m1 + w * m);
      simd::Store2(st.m2 + pa, st.m2 + pb, m2 + w * m * m);
      blend(st.depth, w * zs);
      blend(st.color[0], w * col0);
      blend(st.color[1], w * col1);
      blend(st.color[2], w * col2);
      blend(st.normal[0], w * n0);
      blend(st.normal[1], w * n1);
      blend(st.normal[2], w * n2);
      blend(st.sem[0], w * s0);
      blend(st.sem[1], w * s1);
      blend(st.sem[2], w * s2);
      blend(st.sem[3], w * s3);
      const PM is_median = valid & (t_cur > S(0.5));
      auto keep_where = [&](S* plane_base, const PM& mask, const PV& value) {
        simd::Store2(plane_base + pa, plane_base + pb,
                     simd::Select(mask, value, simd::Load2(plane_base + pa, plane_base + pb)));
      };
      keep_where(st.median_depth, is_median, zs);
      keep_where(st.median_index, is_median, fidxv);
      keep_where(st.last, valid, fidxv + S(1));
      simd::Store2(st.t + pa, st.t + pb, simd::Select(valid, t_test, t_cur));
    }
    evals += int64_t(std::max(0, c1 - c0 + 1)) * std::max(0, r1 - r0 + 1);
    if ((idx & 15) == 15) {
      // Lane-wise minimum over the tile's blocks (a scalar float sum would be a serial chain of
      // 256 additions: the compiler may not reorder it).
      VV all_done = simd::Load(st.done);
      for (int p = kLanes; p < kTilePixels; p += kLanes) {
        const VV d = simd::Load(st.done + p);
        all_done = d < all_done ? d : all_done;
      }
      if (!simd::Any<S>(all_done == S(0))) break;
    }
  }
  for (int r = 0; r < th_px; ++r) {
    for (int c = 0; c < tw_px; ++c) {
      const int p = PlaneIndex(r, c);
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
