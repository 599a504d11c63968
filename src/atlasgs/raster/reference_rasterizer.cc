#include "atlasgs/raster/reference_rasterizer.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "atlasgs/raster/kernels/fast_math.h"

namespace atlasgs {
namespace {

using raster_kernels::kFilterInvSquare;
using raster_kernels::kFilterSize;
using raster_kernels::kNumSemantics;

uint64_t HashCombine(uint64_t h, uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  return h * 0xff51afd7ed558ccdULL;
}

// The depth where the low-pass filter draws (KernelOptions::low_pass_depth), written out plainly:
// the centre's, the intersection's, or the intersection moved along the plane to the disk
// |(u, v)| <= LowPassDepthRadius (the centre's where that is NaN: a ray parallel to the plane).
template <typename S>
S LowPassDepthAt(raster_kernels::LowPassDepth mode, S radius, S centre_z, S intersection_z, S rho3) {
  using raster_kernels::LowPassDepth;
  if (mode == LowPassDepth::kIntersection) return intersection_z;
  if (mode == LowPassDepth::kCentre) return centre_z;
  if (!(rho3 > radius * radius)) return intersection_z;
  const S z = centre_z + radius / std::sqrt(rho3) * (intersection_z - centre_z);
  return std::isnan(z) ? centre_z : z;
}

template <typename S>
struct RefSurfel {
  int64_t index;
  S depth;
  Eigen::Matrix<S, 3, 1> center_view, axis_u, axis_v, normal;  // view space, axes scaled
  S cx, cy;                                                    // AABB centre
  int x0, x1, y0, y1;
  S opacity;
};

}  // namespace

template <typename S>
void ReferenceRasterize(const raster_kernels::SurfelInputs<S>& in,
                        const raster_kernels::CameraParams<S>& cam,
                        const raster_kernels::KernelOptions& opt,
                        const raster_kernels::ImageOutputs<S>& out, int32_t* radii,
                        RasterSignature* signature) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  using Mat3 = Eigen::Matrix<S, 3, 3>;
  Mat3 rcw;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rcw(r, c) = cam.rotation[3 * r + c];
  const Vec3 tcw(cam.translation[0], cam.translation[1], cam.translation[2]);
  Mat3 K = Mat3::Zero();
  K(0, 0) = cam.fx;
  K(1, 1) = cam.fy;
  K(0, 2) = cam.cx;
  K(1, 2) = cam.cy;
  K(2, 2) = 1;
  uint64_t surfel_hash = 0;
  std::vector<RefSurfel<S>> surfels;
  for (int64_t i = 0; i < in.count; ++i) {
    if (radii) radii[i] = 0;
    const Vec3 mean(in.means[3 * i], in.means[3 * i + 1], in.means[3 * i + 2]);
    const Vec3 pv = rcw * mean + tcw;
    const S o = in.opacities[i];
    const S* q = in.quats + 4 * i;
    const S qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    bool ok = pv.z() > S(opt.near_plane) && o >= S(opt.alpha_min) && qn > 0;
    Mat3 rot = Mat3::Identity();
    if (ok) rot = Eigen::Quaternion<S>(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    RefSurfel<S> s;
    s.index = i;
    s.depth = pv.z();
    s.center_view = pv;
    s.axis_u = rcw * (in.scales[2 * i] * rot.col(0));
    s.axis_v = rcw * (in.scales[2 * i + 1] * rot.col(1));
    Vec3 n = rcw * rot.col(2);
    const S cos_view = -pv.dot(n);
    ok = ok && cos_view != 0;
    s.normal = cos_view > 0 ? n : Vec3(-n);
    // AABB of the cutoff circle from the rows of H (building-blocks A3.4).
    Mat3 cols;
    cols << s.axis_u, s.axis_v, pv;
    const Mat3 H = K * cols;
    const S c2 = opt.tight_bbox ? std::max(S(9) + 2 * std::log(o), S(1e-6)) : S(9);
    const Vec3 t(c2, c2, -1);
    const Vec3 tw = H.row(2).transpose();
    const S d = t.dot(tw.cwiseProduct(tw));
    ok = ok && d != 0;
    const Vec3 f = t / d;
    const S px = f.dot(Vec3(H.row(0).transpose()).cwiseProduct(tw));
    const S py = f.dot(Vec3(H.row(1).transpose()).cwiseProduct(tw));
    const S hx = std::sqrt(std::max(S(1e-4), px * px - f.dot(Vec3(H.row(0).transpose()).cwiseAbs2())));
    const S hy = std::sqrt(std::max(S(1e-4), py * py - f.dot(Vec3(H.row(1).transpose()).cwiseAbs2())));
    const S floor_extent = opt.low_pass_filter ? std::sqrt(c2) * S(kFilterSize) : S(0);
    const S ex = std::max(hx, floor_extent), ey = std::max(hy, floor_extent);
    ok = ok && std::isfinite(px) && std::isfinite(py) && std::isfinite(ex) && std::isfinite(ey);
    if (ok) {
      const S x0 = std::max(std::ceil(px - ex - S(0.5)), S(0));
      const S x1 = std::min(std::floor(px + ex - S(0.5)), S(cam.width - 1));
      const S y0 = std::max(std::ceil(py - ey - S(0.5)), S(0));
      const S y1 = std::min(std::floor(py + ey - S(0.5)), S(cam.height - 1));
      ok = x0 <= x1 && y0 <= y1;
      if (ok) {
        s.x0 = int(x0), s.x1 = int(x1), s.y0 = int(y0), s.y1 = int(y1);
        s.cx = px, s.cy = py, s.opacity = o;
        surfels.push_back(s);
        if (radii) radii[i] = int32_t(std::ceil(std::max(ex, ey)));
        surfel_hash = HashCombine(surfel_hash, uint64_t(i));
        surfel_hash = HashCombine(surfel_hash, uint64_t(cos_view > 0));
        surfel_hash = HashCombine(surfel_hash, uint64_t(s.x0) | uint64_t(s.x1) << 16 |
                                                   uint64_t(s.y0) << 32 | uint64_t(s.y1) << 48);
        surfel_hash = HashCombine(surfel_hash, uint64_t(9 + 2 * std::log(o) > S(1e-6)));
      }
    }
  }
  std::stable_sort(surfels.begin(), surfels.end(), [](const RefSurfel<S>& a, const RefSurfel<S>& b) {
    return static_cast<float>(a.depth) < static_cast<float>(b.depth);
  });
  const S near = S(opt.near_plane), far = S(opt.far_plane);
  const S depth_radius = S(raster_kernels::LowPassDepthRadius(opt.alpha_min));
  if (signature) {
    signature->surfel_hash = surfel_hash;
    signature->pixel_hashes.assign(size_t(cam.width) * cam.height, 0);
  }
  for (int j = 0; j < cam.height; ++j) {
    for (int i = 0; i < cam.width; ++i) {
      const S x = S(i) + S(0.5), y = S(j) + S(0.5);
      const Vec3 ray((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1);
      S T = 1, D = 0, M1 = 0, M2 = 0, dist = 0, median = 0;
      S C[3] = {0, 0, 0}, N[3] = {0, 0, 0}, Sem[kNumSemantics] = {0, 0, 0, 0};
      uint64_t h = 0;
      for (const RefSurfel<S>& s : surfels) {
        if (i < s.x0 || i > s.x1 || j < s.y0 || j > s.y1) continue;
        // Ray-plane intersection: center + u axis_u + v axis_v = z ray.
        Mat3 A;
        A << s.axis_u, s.axis_v, -ray;
        uint64_t flags = 0;
        if (A.determinant() == 0) {
          h = HashCombine(h, uint64_t(s.index) << 8 | 1);
          continue;
        }
        const Vec3 sol = A.inverse() * (-s.center_view);
        const S u = sol(0), v = sol(1);
        const S rho3 = u * u + v * v;
        const S rho2 = S(kFilterInvSquare) * ((s.cx - x) * (s.cx - x) + (s.cy - y) * (s.cy - y));
        const bool use_2d = opt.low_pass_filter && rho2 < rho3;
        const S z = use_2d ? LowPassDepthAt(opt.low_pass_depth, depth_radius, s.center_view.z(), sol(2), rho3) : sol(2);
        const S rho = use_2d ? rho2 : rho3;
        flags |= use_2d ? 2 : 0;
        if (use_2d && opt.low_pass_depth == raster_kernels::LowPassDepth::kClamped)  // the clamp's kink
          h = HashCombine(h, rho3 > depth_radius * depth_radius ? 1 : 2);
        if (!(z >= near)) {
          h = HashCombine(h, uint64_t(s.index) << 8 | flags | 4);
          continue;
        }
        const S G = raster_kernels::KernelExp(S(-0.5) * rho);
        const S raw_alpha = s.opacity * G;
        flags |= raw_alpha > S(opt.alpha_max) ? 8 : 0;
        const S alpha = std::min(S(opt.alpha_max), raw_alpha);
        if (!(alpha >= S(opt.alpha_min))) {
          h = HashCombine(h, uint64_t(s.index) << 8 | flags | 16);
          continue;
        }
        const S test_T = T * (1 - alpha);
        if (test_T < S(opt.min_transmittance)) {
          h = HashCombine(h, uint64_t(s.index) << 8 | flags | 32);
          break;
        }
        const S w = alpha * T;
        const S m = far / (far - near) * (1 - near / z);
        dist += w * (m * m * (1 - T) + M2 - 2 * m * M1);
        M1 += w * m;
        M2 += w * m * m;
        D += w * z;
        if (T > S(0.5)) {
          median = z;
          flags |= 64;
        }
        const int64_t k = s.index;
        for (int c = 0; c < 3; ++c) {
          C[c] += w * in.colors[3 * k + c];
          N[c] += w * s.normal(c);
        }
        for (int c = 0; c < kNumSemantics; ++c)
          Sem[c] += w * (in.semantics ? in.semantics[kNumSemantics * k + c] : S(0));
        T = test_T;
        h = HashCombine(h, uint64_t(s.index) << 8 | flags | 128);
      }
      const int64_t pix = int64_t(j) * cam.width + i;
      for (int c = 0; c < 3; ++c) {
        out.color[3 * pix + c] = C[c] + T * cam.background[c];
        out.normal[3 * pix + c] = N[c];
      }
      for (int c = 0; c < kNumSemantics; ++c) out.semantics[kNumSemantics * pix + c] = Sem[c];
      out.depth_sum[pix] = D;
      out.alpha[pix] = 1 - T;
      out.median_depth[pix] = median;
      out.distortion[pix] = dist;
      if (signature) signature->pixel_hashes[pix] = h;
    }
  }
}

template void ReferenceRasterize<float>(const raster_kernels::SurfelInputs<float>&,
                                        const raster_kernels::CameraParams<float>&,
                                        const raster_kernels::KernelOptions&,
                                        const raster_kernels::ImageOutputs<float>&, int32_t*,
                                        RasterSignature*);
template void ReferenceRasterize<double>(const raster_kernels::SurfelInputs<double>&,
                                         const raster_kernels::CameraParams<double>&,
                                         const raster_kernels::KernelOptions&,
                                         const raster_kernels::ImageOutputs<double>&, int32_t*,
                                         RasterSignature*);

}  // namespace atlasgs
