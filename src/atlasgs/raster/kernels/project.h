// Per-surfel preprocessing (building-blocks A3) and its backward (A7.3), for one surfel.
//
// Differences from the reference, all so that the backward is the exact derivative of the forward
// (the reference's backward is an approximation in these places):
// - the AABB centre gradient uses the actual cutoff c^2 (the reference always uses 9 even with
//   TIGHTBBOX = 1) and includes the dependence of c^2 = 9 + 2 ln o on the opacity;
// - the quaternion is normalised here with its gradient (the reference leaves it to autograd).
// - The support is the rectangle |x - centre| <= extent per pixel (extent = max(AABB half
//   extent, c * kFilterSize)), not the set of 16x16 tiles touched by the square of side 2 ceil(r):
//   the image no longer depends on tile alignment and each surfel is evaluated on fewer pixels.
//   At the edge of the rectangle alpha ~ 0.011 with TIGHTBBOX, as at the reference's tile edges.
#pragma once

#include <algorithm>
#include <cmath>

#include "atlasgs/raster/kernels/fast_math.h"
#include "atlasgs/raster/kernels/kernel_types.h"

namespace atlasgs::raster_kernels {

// Rotation matrix (row-major) of the unit quaternion (w, x, y, z).
template <typename S>
inline void QuatToRotation(const S q[4], S r[9]) {
  const S w = q[0], x = q[1], y = q[2], z = q[3];
  r[0] = 1 - 2 * (y * y + z * z);
  r[1] = 2 * (x * y - w * z);
  r[2] = 2 * (x * z + w * y);
  r[3] = 2 * (x * y + w * z);
  r[4] = 1 - 2 * (x * x + z * z);
  r[5] = 2 * (y * z - w * x);
  r[6] = 2 * (x * z - w * y);
  r[7] = 2 * (y * z + w * x);
  r[8] = 1 - 2 * (x * x + y * y);
}

// dL/dq (unit quaternion) from dL/dR (row-major).
template <typename S>
inline void QuatToRotationBackward(const S q[4], const S g[9], S dq[4]) {
  const S w = q[0], x = q[1], y = q[2], z = q[3];
  dq[0] = 2 * (-z * g[1] + y * g[2] + z * g[3] - x * g[5] - y * g[6] + x * g[7]);
  dq[1] = 2 * (y * g[1] + z * g[2] + y * g[3] - 2 * x * g[4] - w * g[5] + z * g[6] + w * g[7] -
               2 * x * g[8]);
  dq[2] = 2 * (-2 * y * g[0] + x * g[1] + w * g[2] + x * g[3] + z * g[5] - w * g[6] + z * g[7] -
               2 * y * g[8]);
  dq[3] = 2 * (-2 * z * g[0] - w * g[1] + x * g[2] + w * g[3] - 2 * z * g[4] + y * g[5] +
               x * g[6] + y * g[7]);
}

// Intermediate per-surfel quantities, shared by the forward and the backward.
// Always double: the preprocessing runs in double for both kernel scalars (it is per surfel and
// cheap), which keeps the float H accurate to 0.5 ulp.
struct SurfelGeometry {
  using S = double;
  S qn[4];      // unit quaternion
  S qnorm;      // |q| before normalisation
  S rot[9];     // R(qn), row-major; columns t_u, t_v, t_w
  S sign;       // +-1: normal flip so that it faces the camera
  S c2;         // cutoff^2
  bool c2_active;  // c2 = 9 + 2 ln o (not clamped, tight bbox): depends on the opacity
  int32_t origin[2];  // the splat's integer pixel origin
  S opacity;          // the input opacity (the cutoff's gradient divides by it)
  S d;          // c2 (tw0^2 + tw1^2) - tw2^2
  S scale[2];   // (s_u, s_v)
  S tu[3], tv[3], tw[3], center[2];  // the splat's H rows and AABB centre, before rounding to S
};

// Projects surfel i. Returns false if it is culled (near plane, zero-norm quaternion, opacity below
// alpha_min so that it can never pass the alpha threshold, degenerate conic, empty support).
template <typename T>
bool ProjectSurfel(const SurfelInputs<T>& in, int64_t i, const CameraParams<double>& cam,
                   const KernelOptions& opt, Splat<T>* out, SurfelGeometry* geo) {
  using S = double;
  const S mean[3] = {S(in.means[3 * i]), S(in.means[3 * i + 1]), S(in.means[3 * i + 2])};
  S pv[3];
  MatVec3(cam.rotation, mean, pv);
  for (int k = 0; k < 3; ++k) pv[k] += cam.translation[k];
  if (!(pv[2] > S(opt.near_plane))) return false;
  const S opacity = S(in.opacities[i]);
  if (!(opacity >= S(opt.alpha_min))) return false;
  const S q[4] = {S(in.quats[4 * i]), S(in.quats[4 * i + 1]), S(in.quats[4 * i + 2]),
                  S(in.quats[4 * i + 3])};
  const S qnorm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(qnorm > 0) || !std::isfinite(qnorm)) return false;
  S qn[4] = {q[0] / qnorm, q[1] / qnorm, q[2] / qnorm, q[3] / qnorm};
  S rot[9];
  QuatToRotation(qn, rot);
  const S su = S(in.scales[2 * i]), sv = S(in.scales[2 * i + 1]);
  // View-space columns a = R_cw s_u t_u, b = R_cw s_v t_v, c = p_view.
  const S tu_w[3] = {su * rot[0], su * rot[3], su * rot[6]};
  const S tv_w[3] = {sv * rot[1], sv * rot[4], sv * rot[7]};
  const S tn_w[3] = {rot[2], rot[5], rot[8]};
  S a[3], b[3], nv[3];
  MatVec3(cam.rotation, tu_w, a);
  MatVec3(cam.rotation, tv_w, b);
  MatVec3(cam.rotation, tn_w, nv);
  SurfelGeometry local_geo;
  SurfelGeometry& h = geo ? *geo : local_geo;  // double H, rounded into the splat at the end
  Splat<T>& s = *out;
  // Integer origin near the projected centre (clamped so that it fits the image's neighbourhood).
  const S proj_x = cam.fx * pv[0] / pv[2] + cam.cx, proj_y = cam.fy * pv[1] / pv[2] + cam.cy;
  if (!std::isfinite(proj_x) || !std::isfinite(proj_y)) return false;
  s.origin_x = static_cast<int32_t>(std::floor(std::clamp(proj_x, S(-cam.width), S(2 * cam.width))));
  s.origin_y = static_cast<int32_t>(std::floor(std::clamp(proj_y, S(-cam.height), S(2 * cam.height))));
  const S cx = cam.cx - S(s.origin_x), cy = cam.cy - S(s.origin_y);
  h.tu[0] = cam.fx * a[0] + cx * a[2];
  h.tu[1] = cam.fx * b[0] + cx * b[2];
  h.tu[2] = cam.fx * pv[0] + cx * pv[2];
  h.tv[0] = cam.fy * a[1] + cy * a[2];
  h.tv[1] = cam.fy * b[1] + cy * b[2];
  h.tv[2] = cam.fy * pv[1] + cy * pv[2];
  h.tw[0] = a[2];
  h.tw[1] = b[2];
  h.tw[2] = pv[2];
  // Dual visibility: the normal faces the camera; edge-on (cos == 0) surfels are skipped.
  const S cos_view = -Dot3(pv, nv);
  if (cos_view == 0 || !std::isfinite(cos_view)) return false;
  const S sign = cos_view > 0 ? S(1) : S(-1);
  for (int k = 0; k < 3; ++k) s.normal[k] = T(sign * nv[k]);
  // Screen AABB of the cutoff circle u^2 + v^2 = c^2 (dual conic), building-blocks A3.4.
  S c2 = 9;
  bool c2_active = false;
  if (opt.tight_bbox) {
    const S c2_raw = 9 + 2 * std::log(opacity);
    c2_active = c2_raw > S(1e-6);
    c2 = c2_active ? c2_raw : S(1e-6);
  }
  const S d = c2 * (h.tw[0] * h.tw[0] + h.tw[1] * h.tw[1]) - h.tw[2] * h.tw[2];
  if (d == 0 || !std::isfinite(d)) return false;
  const S f[3] = {c2 / d, c2 / d, -1 / d};
  const S px = f[0] * h.tu[0] * h.tw[0] + f[1] * h.tu[1] * h.tw[1] + f[2] * h.tu[2] * h.tw[2];
  const S py = f[0] * h.tv[0] * h.tw[0] + f[1] * h.tv[1] * h.tw[1] + f[2] * h.tv[2] * h.tw[2];
  const S hx0 = px * px - (f[0] * h.tu[0] * h.tu[0] + f[1] * h.tu[1] * h.tu[1] +
                           f[2] * h.tu[2] * h.tu[2]);
  const S hy0 = py * py - (f[0] * h.tv[0] * h.tv[0] + f[1] * h.tv[1] * h.tv[1] +
                           f[2] * h.tv[2] * h.tv[2]);
  S ex = std::sqrt(std::max(S(1e-4), hx0));
  S ey = std::sqrt(std::max(S(1e-4), hy0));
  if (opt.low_pass_filter) {
    const S floor_extent = std::sqrt(c2) * S(kFilterSize);
    ex = std::max(ex, floor_extent);
    ey = std::max(ey, floor_extent);
  }
  if (!std::isfinite(px) || !std::isfinite(py) || !std::isfinite(ex) || !std::isfinite(ey))
    return false;
  // Pixel i is in the support iff |i + 0.5 - px| <= ex (px, py absolute here).
  const S px_abs = px + S(s.origin_x), py_abs = py + S(s.origin_y);
  const S x0 = std::max(std::ceil(px_abs - ex - S(0.5)), S(0));
  const S x1 = std::min(std::floor(px_abs + ex - S(0.5)), S(cam.width - 1));
  const S y0 = std::max(std::ceil(py_abs - ey - S(0.5)), S(0));
  const S y1 = std::min(std::floor(py_abs + ey - S(0.5)), S(cam.height - 1));
  if (!(x0 <= x1) || !(y0 <= y1)) return false;
  s.x0 = static_cast<int32_t>(x0);
  s.x1 = static_cast<int32_t>(x1);
  s.y0 = static_cast<int32_t>(y0);
  s.y1 = static_cast<int32_t>(y1);
  h.center[0] = px;
  h.center[1] = py;
  for (int k = 0; k < 3; ++k) {
    s.tu[k] = T(h.tu[k]);
    s.tv[k] = T(h.tv[k]);
    s.tw[k] = T(h.tw[k]);
  }
  s.center[0] = T(px);
  s.center[1] = T(py);
  s.opacity = in.opacities[i];
  for (int k = 0; k < 3; ++k) s.color[k] = in.colors[3 * i + k];
  for (int k = 0; k < kNumSemantics; ++k)
    s.semantics[k] = in.semantics ? in.semantics[kNumSemantics * i + k] : T(0);
  s.depth = T(pv[2]);
  s.source = static_cast<int32_t>(i);
  s.radius = static_cast<int32_t>(std::min(std::ceil(std::max(ex, ey)), S(1 << 30)));
  if (geo) {  // (geo == &h: tu, tv, tw, center already written)
    for (int k = 0; k < 4; ++k) geo->qn[k] = qn[k];
    geo->qnorm = qnorm;
    for (int k = 0; k < 9; ++k) geo->rot[k] = rot[k];
    geo->sign = sign;
    geo->c2 = c2;
    geo->c2_active = c2_active;
    geo->origin[0] = s.origin_x;
    geo->origin[1] = s.origin_y;
    geo->opacity = opacity;
    geo->d = d;
    geo->scale[0] = su;
    geo->scale[1] = sv;
  }
  return true;
}

// Backward of ProjectSurfel for visible surfel i, from what ProjectSurfel kept in `geo` (not the
// splat: the splats are in depth order, and the backward visits the surfels in input order): g is
// the SplatGrad-layout gradient accumulated over pixels. Writes the gradients of surfel i into
// `out`.
//
// grad2d (densification statistic) is the reference's "hack" (backward.cu preprocessCUDA):
// (dL/dTu.z * Tw.z * W/2, dL/dTv.z * Tw.z * H/2) where dL/dTu.z, dL/dTv.z are accumulated only
// over pixels where the 3D Gaussian (not the low-pass filter) was active. Since the projected
// centre is Tu.z / Tw.z, this is the gradient w.r.t. the projected centre in NDC units
// (pixels * W/2), i.e. the scale that AtlasGS' 2e-4 growth threshold was tuned to.
template <typename T>
void ProjectSurfelBackward(const CameraParams<double>& cam, int64_t i, const SurfelGeometry& geo, const T* g_in,
                           const SurfelGrads<T>& out) {
  using S = double;
  S g[SplatGrad::kSize];
  for (int k = 0; k < SplatGrad::kSize; ++k) g[k] = S(g_in[k]);
  const SurfelGeometry& s = geo;  // double H rows and centre
  S dtu[3], dtv[3], dtw[3];
  for (int k = 0; k < 3; ++k) {
    dtu[k] = g[SplatGrad::kTu + k];
    dtv[k] = g[SplatGrad::kTv + k];
    dtw[k] = g[SplatGrad::kTw + k];
  }
  S dopacity = g[SplatGrad::kOpacity];
  if (out.grad2d) {
    out.grad2d[2 * i] = T(g[SplatGrad::kGrowth] * s.tw[2] * S(0.5) * S(cam.width));
    out.grad2d[2 * i + 1] = T(g[SplatGrad::kGrowth + 1] * s.tw[2] * S(0.5) * S(cam.height));
  }
  // Low-pass centre (px, py) = (t.(tu*tw), t.(tv*tw)) / d, t = (c2, c2, -1), d = t.(tw*tw).
  const S gx = g[SplatGrad::kCenter], gy = g[SplatGrad::kCenter + 1];
  if (gx != 0 || gy != 0) {
    const S t[3] = {geo.c2, geo.c2, S(-1)};
    const S inv_d = 1 / geo.d;
    const S px = s.center[0], py = s.center[1];
    for (int k = 0; k < 3; ++k) {
      dtu[k] += gx * t[k] * s.tw[k] * inv_d;
      dtv[k] += gy * t[k] * s.tw[k] * inv_d;
      dtw[k] += (gx * t[k] * s.tu[k] + gy * t[k] * s.tv[k] -
                 2 * (gx * px + gy * py) * t[k] * s.tw[k]) * inv_d;
    }
    if (geo.c2_active) {
      const S dd_dc2 = s.tw[0] * s.tw[0] + s.tw[1] * s.tw[1];
      const S dpx_dc2 = (s.tu[0] * s.tw[0] + s.tu[1] * s.tw[1] - px * dd_dc2) * inv_d;
      const S dpy_dc2 = (s.tv[0] * s.tw[0] + s.tv[1] * s.tw[1] - py * dd_dc2) * inv_d;
      dopacity += (gx * dpx_dc2 + gy * dpy_dc2) * 2 / geo.opacity;
    }
  }
  // H = K' [a | b | c] with K' the intrinsics relative to the splat's origin:
  // dL/d(column j) = K'^T dL/dH[:, j].
  const S cx = cam.cx - S(geo.origin[0]), cy = cam.cy - S(geo.origin[1]);
  const S da[3] = {cam.fx * dtu[0], cam.fy * dtv[0], cx * dtu[0] + cy * dtv[0] + dtw[0]};
  const S db[3] = {cam.fx * dtu[1], cam.fy * dtv[1], cx * dtu[1] + cy * dtv[1] + dtw[1]};
  const S dc[3] = {cam.fx * dtu[2], cam.fy * dtv[2], cx * dtu[2] + cy * dtv[2] + dtw[2]};
  S dsu_tu[3], dsv_tv[3], dmean[3], dtn[3];
  MatTVec3(cam.rotation, da, dsu_tu);
  MatTVec3(cam.rotation, db, dsv_tv);
  MatTVec3(cam.rotation, dc, dmean);
  S dn_view[3] = {g[SplatGrad::kNormal], g[SplatGrad::kNormal + 1], g[SplatGrad::kNormal + 2]};
  MatTVec3(cam.rotation, dn_view, dtn);
  const S su = geo.scale[0], sv = geo.scale[1];
  const S* r = geo.rot;
  for (int k = 0; k < 3; ++k) out.means[3 * i + k] = T(dmean[k]);
  out.scales[2 * i] = T(dsu_tu[0] * r[0] + dsu_tu[1] * r[3] + dsu_tu[2] * r[6]);
  out.scales[2 * i + 1] = T(dsv_tv[0] * r[1] + dsv_tv[1] * r[4] + dsv_tv[2] * r[7]);
  S drot[9];
  for (int k = 0; k < 3; ++k) {
    drot[3 * k + 0] = su * dsu_tu[k];
    drot[3 * k + 1] = sv * dsv_tv[k];
    drot[3 * k + 2] = geo.sign * dtn[k];
  }
  S dqn[4];
  QuatToRotationBackward(geo.qn, drot, dqn);
  const S proj = geo.qn[0] * dqn[0] + geo.qn[1] * dqn[1] + geo.qn[2] * dqn[2] + geo.qn[3] * dqn[3];
  for (int k = 0; k < 4; ++k) out.quats[4 * i + k] = T((dqn[k] - geo.qn[k] * proj) / geo.qnorm);
  out.opacities[i] = T(dopacity);
  for (int k = 0; k < 3; ++k) out.colors[3 * i + k] = T(g[SplatGrad::kColor + k]);
  if (out.semantics)
    for (int k = 0; k < kNumSemantics; ++k)
      out.semantics[kNumSemantics * i + k] = T(g[SplatGrad::kSemantics + k]);
}

}  // namespace atlasgs::raster_kernels
