// Per-pixel losses as single autograd nodes with hand-written backward passes, where the torch
// composition (one node and one full-size temporary per op) dominated the losses' time: SSIM (ten
// grouped convolutions and ~25 elementwise ops), the semantic cross-entropy (seven ops), the
// normals of the rendered depth (~15 ops) and the cosine distances to the normal prior (eight ops
// each), the per-pixel normalisations of the rendered normal and semantics (five and four ops,
// twice as many in the backward), and the scale-and-shift invariant depth loss (~40 ops). They
// match those compositions to float rounding (losses_test keeps them as references).
//
// SSIM: with M = G * u the zero-padded separable Gaussian filter of a map u (symmetric taps), the
// transpose of u -> M is the same filter, so dL/du = G * dL/dM. SSIM per pixel is a function of the
// five moments (mu_x, mu_y, E[x^2], E[y^2], E[xy]); its partial derivatives are filtered back and
// chained through x^2 and xy.
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "atlasgs/train/losses.h"
#include "atlasgs/util/cpu_dispatch.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

constexpr int kRadius = 5, kTaps = 2 * kRadius + 1;
constexpr double kC1 = 0.01 * 0.01, kC2 = 0.03 * 0.03;
constexpr double kCosineEps = 1e-8;  // F.cosine_similarity's

// The sums of part(j) (N values each) over parts j < parts, the parts computed in parallel and
// added in order of j: the value does not depend on the thread count (an OpenMP reduction would).
template <int N, typename Part>
std::array<double, N> OrderedSums(int64_t parts, Part part) {
  std::vector<std::array<double, N>> sums(parts);
#pragma omp parallel for schedule(static)
  for (int64_t j = 0; j < parts; ++j) sums[j] = part(j);
  std::array<double, N> total{};
  for (const auto& v : sums)
    for (int k = 0; k < N; ++k) total[k] += v[k];
  return total;
}

// The sum of chunk_sum(begin, end) over fixed chunks [begin, end) of [0, n), as above.
constexpr int64_t kSumChunk = 4096;
template <typename ChunkSum>
double OrderedChunkSum(int64_t n, ChunkSum chunk_sum) {
  return OrderedSums<1>((n + kSumChunk - 1) / kSumChunk, [&](int64_t c) {
    return std::array<double, 1>{chunk_sum(c * kSumChunk, std::min(n, (c + 1) * kSumChunk))};
  })[0];
}

// sum_i term(i) for i < n, as above.
template <typename Term>
double OrderedSum(int64_t n, Term term) {
  return OrderedChunkSum(n, [&](int64_t begin, int64_t end) {
    double sum = 0;
    for (int64_t i = begin; i < end; ++i) sum += term(i);
    return sum;
  });
}

std::array<double, kTaps> GaussianTaps() {
  std::array<double, kTaps> g{};
  double sum = 0;
  for (int i = 0; i < kTaps; ++i) sum += (g[i] = std::exp(-double((i - kRadius) * (i - kRadius)) / (2 * 1.5 * 1.5)));
  for (double& v : g) v /= sum;
  return g;
}

// One row of the separable filter: horizontally from a zero-padded row (a tap steps c values), or
// vertically from the kTaps rows around the output row.
// (The taps and row pointers are copied to locals and dst is restrict: otherwise the compiler must
// assume a store to dst changes them, and the loop stays scalar.)
template <typename S>
ATLASGS_CPU_CLONES void FilterRowHorizontal(const S* taps, const S* __restrict padded, int64_t row, int64_t c,
                                            S* __restrict dst) {
  S t[kTaps];
  for (int k = 0; k < kTaps; ++k) t[k] = taps[k];
  for (int64_t i = 0; i < row; ++i) {
    S sum = 0;
    for (int k = 0; k < kTaps; ++k) sum += t[k] * padded[i + k * c];
    dst[i] = sum;
  }
}
template <typename S>
ATLASGS_CPU_CLONES void FilterRowVertical(const S* taps, const S* const* rows, int64_t row, S* __restrict dst) {
  S t[kTaps];
  const S* __restrict r[kTaps];
  for (int k = 0; k < kTaps; ++k) t[k] = taps[k], r[k] = rows[k];
  for (int64_t i = 0; i < row; ++i) {
    S sum = 0;
    for (int k = 0; k < kTaps; ++k) sum += t[k] * r[k][i];
    dst[i] = sum;
  }
}

// Filters `count` planes of [h][w*c] (channels interleaved: a tap steps c values) into `out`, zero
// padding at every border. Plane m's input is read a row at a time through load(m, row, buf), which
// writes w*c values to buf, so products like x*y need no stored plane; `out` must not be an input.
// Each (plane, band of rows) is one work item that keeps its last kTaps horizontally filtered rows in
// a ring, so the intermediate stays in the cache; a band recomputes the kRadius rows on either side.
// Every output is sum_k tap_k x_k in tap order, as a plain two-pass filter computes it.
template <typename S, typename Load>
void Filter(int count, int64_t h, int64_t w, int64_t c, Load load, S* const* out) {
  static const std::array<double, kTaps> taps_d = GaussianTaps();
  S taps[kTaps];
  for (int k = 0; k < kTaps; ++k) taps[k] = S(taps_d[k]);
  const int64_t row = w * c, pad = kRadius * c;
  const int bands = std::max(1, omp_get_max_threads());  // count x bands items share the threads evenly
  const int64_t band_rows = (h + bands - 1) / bands;
#pragma omp parallel
  {
    std::vector<S> buf(row + 2 * pad, S(0));  // the padding stays zero
    std::vector<S> ring(size_t(kTaps) * row);
#pragma omp for collapse(2) schedule(static)
    for (int m = 0; m < count; ++m)
      for (int b = 0; b < bands; ++b) {
        const int64_t y0 = b * band_rows, y1 = std::min(h, y0 + band_rows);
        if (y0 >= y1) continue;
        // Horizontally filtered row r (zero outside the image) into its ring slot.
        auto horizontal = [&](int64_t r) {
          S* dst = ring.data() + ((r + kTaps) % kTaps) * row;
          if (r < 0 || r >= h) {
            std::fill(dst, dst + row, S(0));
            return;
          }
          load(m, r, buf.data() + pad);
          FilterRowHorizontal<S>(taps, buf.data(), row, c, dst);
        };
        for (int64_t r = y0 - kRadius; r < y0 + kRadius; ++r) horizontal(r);
        for (int64_t y = y0; y < y1; ++y) {
          horizontal(y + kRadius);
          const S* rows[kTaps];
          for (int k = 0; k < kTaps; ++k) rows[k] = ring.data() + ((y - kRadius + k + kTaps) % kTaps) * row;
          FilterRowVertical<S>(taps, rows, row, out[m] + y * row);
        }
      }
  }
}

enum Moment { kMuX, kMuY, kXX, kYY, kXY, kNumMoments };
// Partial derivatives of SSIM saved for the backward: w.r.t. mu_x, E[x^2] (the same as w.r.t.
// E[y^2]), E[xy], and mu_y when the target needs a gradient too.
enum Partial { kDMuX, kDSq, kDXY, kDMuY, kNumPartials };

// SSIM per pixel i in [begin, end) into ssim[i - begin] from the five moments, and its partials
// where `partials` is given (that of mu_y only with grad_y).
template <typename S>
ATLASGS_CPU_CLONES void SsimRange(const S* const* planes, int64_t begin, int64_t end, S* const* partials,
                                  bool grad_y, S* ssim) {
  for (int64_t i = begin; i < end; ++i) {
    const S mx = planes[kMuX][i], my = planes[kMuY][i];
    const S a1 = 2 * mx * my + S(kC1), a2 = 2 * (planes[kXY][i] - mx * my) + S(kC2);
    const S b1 = mx * mx + my * my + S(kC1), b2 = planes[kXX][i] - mx * mx + planes[kYY][i] - my * my + S(kC2);
    const S inv = 1 / (b1 * b2), value = a1 * a2 * inv;
    ssim[i - begin] = value;
    if (partials) {
      partials[kDXY][i] = 2 * a1 * inv;
      partials[kDSq][i] = -value / b2;
      const S diff = 2 * (a2 - a1) * inv, ratio = 2 * value * (1 / b2 - 1 / b1);
      partials[kDMuX][i] = my * diff + mx * ratio;
      if (grad_y) partials[kDMuY][i] = mx * diff + my * ratio;
    }
  }
}

template <typename S>
double Forward(const S* x, const S* y, int64_t h, int64_t w, int64_t c, bool grad_x, bool grad_y, S* const* partials) {
  const int64_t row = w * c, n = h * row;
  std::vector<S> moments(size_t(kNumMoments) * n);
  S* planes[kNumMoments];
  for (int m = 0; m < kNumMoments; ++m) planes[m] = moments.data() + size_t(m) * n;
  Filter<S>(
      kNumMoments, h, w, c,
      [&](int m, int64_t r, S* buf) {
        const S* a = x + r * row;
        const S* b = y + r * row;
        switch (m) {
          case kMuX: std::copy(a, a + row, buf); break;
          case kMuY: std::copy(b, b + row, buf); break;
          case kXX: for (int64_t i = 0; i < row; ++i) buf[i] = a[i] * a[i]; break;
          case kYY: for (int64_t i = 0; i < row; ++i) buf[i] = b[i] * b[i]; break;
          default: for (int64_t i = 0; i < row; ++i) buf[i] = a[i] * b[i]; break;
        }
      },
      planes);
  // SSIM and its partials per pixel, a chunk at a time (a loop the compiler vectorises).
  S* const* wanted = grad_x || grad_y ? partials : nullptr;
  return OrderedChunkSum(n, [&](int64_t begin, int64_t end) {
           S ssim[kSumChunk];
           SsimRange<S>(planes, begin, end, wanted, grad_y, ssim);
           double sum = 0;
           for (int64_t i = 0; i < end - begin; ++i) sum += ssim[i];
           return sum;
         }) /
         n;
}

// dL/du for u = x (own = x, other = y) or u = y (own = y, other = x):
// scale * (G*dmu_u + 2 u G*dE[u^2] + other G*dE[xy]), with the partials filtered.
template <typename S>
ATLASGS_CPU_CLONES void ChainRange(const S* own, const S* other, const S* f_mu, const S* f_sq, const S* f_xy,
                                   S scale, int64_t begin, int64_t end, S* out) {
  for (int64_t i = begin; i < end; ++i) out[i] = scale * (f_mu[i] + 2 * own[i] * f_sq[i] + other[i] * f_xy[i]);
}
template <typename S>
void Chain(const S* own, const S* other, const S* f_mu, const S* f_sq, const S* f_xy, S scale, int64_t n, S* out) {
  constexpr int64_t kChunk = 4096;
#pragma omp parallel for schedule(static)
  for (int64_t begin = 0; begin < n; begin += kChunk)
    ChainRange<S>(own, other, f_mu, f_sq, f_xy, scale, begin, std::min(n, begin + kChunk), out);
}

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

class SsimFunction : public torch::autograd::Function<SsimFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor image, torch::Tensor target) {
    const torch::Tensor x = image.contiguous(), y = target.contiguous();
    const int64_t h = x.size(0), w = x.size(1), c = x.size(2);
    const bool grad_x = image.requires_grad(), grad_y = target.requires_grad();
    const int num_partials = grad_y ? kNumPartials : (grad_x ? kDMuY : 0);
    torch::Tensor partials = torch::empty({num_partials, h, w, c}, x.options());
    double value = 0;
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "Ssim", [&] {
      scalar_t* planes[kNumPartials] = {};
      for (int m = 0; m < num_partials; ++m) planes[m] = partials[m].data_ptr<scalar_t>();
      value = Forward<scalar_t>(x.data_ptr<scalar_t>(), y.data_ptr<scalar_t>(), h, w, c, grad_x, grad_y, planes);
    });
    ctx->save_for_backward({x, y, partials});
    return torch::full({}, value, x.options());
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &x = saved[0], &y = saved[1], &partials = saved[2];
    const int64_t h = x.size(0), w = x.size(1), c = x.size(2), n = h * w * c, row = w * c;
    const bool grad_x = ctx->needs_input_grad(0), grad_y = ctx->needs_input_grad(1) && partials.size(0) == kNumPartials;
    torch::Tensor filtered = torch::empty_like(partials), dx, dy;
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "SsimBackward", [&] {
      const int count = int(partials.size(0));
      const scalar_t* in = partials.data_ptr<scalar_t>();
      scalar_t* planes[kNumPartials] = {};
      for (int m = 0; m < count; ++m) planes[m] = filtered.data_ptr<scalar_t>() + size_t(m) * n;
      Filter<scalar_t>(
          count, h, w, c,
          [&](int m, int64_t r, scalar_t* buf) {
            const scalar_t* src = in + size_t(m) * n + r * row;
            std::copy(src, src + row, buf);
          },
          planes);
      const scalar_t scale = scalar_t(grads[0].item<double>() / double(n));
      const scalar_t* xp = x.data_ptr<scalar_t>();
      const scalar_t* yp = y.data_ptr<scalar_t>();
      if (grad_x) {
        dx = torch::empty_like(x);
        Chain<scalar_t>(xp, yp, planes[kDMuX], planes[kDSq], planes[kDXY], scale, n, dx.data_ptr<scalar_t>());
      }
      if (grad_y) {
        dy = torch::empty_like(y);
        Chain<scalar_t>(yp, xp, planes[kDMuY], planes[kDSq], planes[kDXY], scale, n, dy.data_ptr<scalar_t>());
      }
    });
    return {dx, dy};
  }
};

// Soft-label cross-entropy of the reference's semantic term in one pass, forward and backward:
// per pixel, s = clamp(S, 1e-6, 1 - 1e-6), l = log s, ce = -sum_k p_k (l_k - log sum_j s_j)
// (log_softmax of log-probabilities), loss = mean(conf * ce). d ce / d l_k = P softmax_k - p_k with
// P = sum_k p_k and softmax_k = s_k / sum_j s_j; clamp passes the gradient only inside its range.
class SemanticLossFunction : public torch::autograd::Function<SemanticLossFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor semantics, torch::Tensor target, torch::Tensor conf) {
    const torch::Tensor s = semantics.contiguous(), p = target.contiguous().to(s.scalar_type()),
                        w = conf.contiguous().to(s.scalar_type());
    const int64_t k = s.size(-1), n = s.numel() / k;
    torch::Tensor grad = torch::empty_like(s);  // d(conf * ce)/dS per pixel, scaled in the backward
    double value = 0;
    AT_DISPATCH_FLOATING_TYPES(s.scalar_type(), "SemanticLoss", [&] {
      const scalar_t* sp = s.data_ptr<scalar_t>();
      const scalar_t* pp = p.data_ptr<scalar_t>();
      const scalar_t* wp = w.data_ptr<scalar_t>();
      scalar_t* gp = grad.data_ptr<scalar_t>();
      const scalar_t lo = scalar_t(1e-6), hi = scalar_t(1 - 1e-6);
      value = OrderedSum(n, [&](int64_t i) {
        const scalar_t* si = sp + i * k;
        const scalar_t* pi = pp + i * k;
        scalar_t sum_s = 0, sum_p = 0, dot = 0;
        for (int64_t j = 0; j < k; ++j) {
          const scalar_t c = std::min(std::max(si[j], lo), hi);
          sum_s += c, sum_p += pi[j];
          // A class of target probability 0 adds 0 * log(c) = -0, which leaves the sum as it is: no
          // log for it (quantised pseudo-labels are mostly zeros; the log is the cost here).
          if (pi[j] != 0) dot += pi[j] * std::log(c);
        }
        const scalar_t lse = std::log(sum_s);
        for (int64_t j = 0; j < k; ++j) {
          const scalar_t c = std::min(std::max(si[j], lo), hi);
          const bool inside = si[j] >= lo && si[j] <= hi;
          gp[i * k + j] = inside ? wp[i] * (sum_p * c / sum_s - pi[j]) / c : scalar_t(0);
        }
        return double(wp[i] * (sum_p * lse - dot));
      });
    });
    ctx->save_for_backward({grad});
    return torch::full({}, value / double(n), s.options());
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const torch::Tensor grad = ctx->get_saved_variables()[0];
    const int64_t n = grad.numel() / grad.size(-1);
    return {grad * (grads[0] / double(n)), torch::Tensor(), torch::Tensor()};
  }
};

// Normals of a z-depth map from central differences of its back-projected points (see losses.h).
// The backward recomputes the cross product per pixel and gathers each point's gradient from its
// four neighbours' difference vectors, so no two threads write one pixel.
constexpr double kNormalizeEps = 1e-12;  // F::normalize's

inline void Cross(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1], c[1] = a[2] * b[0] - a[0] * b[2], c[2] = a[0] * b[1] - a[1] * b[0];
}

template <typename S>
struct DepthNormalGeometry {
  int64_t h, w;
  S fx, fy, cx, cy;
  S Rx(int64_t x) const { return (S(x) + S(0.5) - cx) / fx; }
  S Ry(int64_t y) const { return (S(y) + S(0.5) - cy) / fy; }
  void Point(const S* d, int64_t y, int64_t x, S* p) const {
    const S z = d[y * w + x];
    p[0] = z * Rx(x), p[1] = z * Ry(y), p[2] = z;
  }
  bool Interior(int64_t y, int64_t x) const { return y > 0 && y < h - 1 && x > 0 && x < w - 1; }
  // The point differences (y+1 minus y-1, x+1 minus x-1) at an interior pixel, taken in S as the
  // torch composition does.
  void Differences(const S* d, int64_t y, int64_t x, double* dy, double* dx) const {
    S up[3], down[3], left[3], right[3];
    Point(d, y - 1, x, up), Point(d, y + 1, x, down), Point(d, y, x - 1, left), Point(d, y, x + 1, right);
    for (int k = 0; k < 3; ++k) dy[k] = double(S(down[k] - up[k])), dx[k] = double(S(right[k] - left[k]));
  }
  void Cross(const S* d, int64_t y, int64_t x, double* c) const {
    double dy[3], dx[3];
    Differences(d, y, x, dy, dx);
    atlasgs::Cross(dy, dx, c);
  }
};

template <typename S>
void DepthNormalForward(const DepthNormalGeometry<S>& geo, const S* dp, S* np) {
  const int64_t h = geo.h, w = geo.w;
#pragma omp parallel for schedule(static)
  for (int64_t y = 1; y < h - 1; ++y)
    for (int64_t x = 1; x < w - 1; ++x) {
      double c[3];
      geo.Cross(dp, y, x, c);
      const double len = std::max(std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), kNormalizeEps);
      for (int k = 0; k < 3; ++k) np[(y * w + x) * 3 + k] = S(c[k] / len);
    }
}

// ep: [h][w][6], per interior pixel the gradient of its row and column difference vectors.
template <typename S>
void DepthNormalBackward(const DepthNormalGeometry<S>& geo, const S* dp, const S* gp, S* ep, S* out) {
  const int64_t h = geo.h, w = geo.w;
#pragma omp parallel for schedule(static)
  for (int64_t y = 1; y < h - 1; ++y)
    for (int64_t x = 1; x < w - 1; ++x) {
      double dy[3], dx[3], c[3];
      geo.Differences(dp, y, x, dy, dx);
      Cross(dy, dx, c);
      const double norm = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
      const S* gi = gp + (y * w + x) * 3;
      // n = c / max(|c|, eps): dn/dc g = (g - n (n . g)) / |c| above eps, g / eps below.
      double gc[3];
      if (norm > kNormalizeEps) {
        const double dot = (c[0] * gi[0] + c[1] * gi[1] + c[2] * gi[2]) / norm;
        for (int j = 0; j < 3; ++j) gc[j] = (gi[j] - c[j] / norm * dot) / norm;
      } else {
        for (int j = 0; j < 3; ++j) gc[j] = gi[j] / kNormalizeEps;
      }
      double g_dy[3], g_dx[3];
      Cross(dx, gc, g_dy);  // c = dy x dx: dL/ddy = dx x gc, dL/ddx = gc x dy
      Cross(gc, dy, g_dx);
      S* e = ep + (y * w + x) * 6;
      for (int j = 0; j < 3; ++j) e[j] = S(g_dy[j]), e[3 + j] = S(g_dx[j]);
    }
#pragma omp parallel for schedule(static)
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      // Point (y, x) is `down` of (y-1, x), `up` of (y+1, x), `right` of (y, x-1), `left` of (y, x+1).
      double g[3] = {0, 0, 0};
      auto add = [&](int64_t yy, int64_t xx, int offset, double sign) {
        if (!geo.Interior(yy, xx)) return;
        const S* e = ep + (yy * w + xx) * 6 + offset;
        for (int j = 0; j < 3; ++j) g[j] += sign * e[j];
      };
      add(y - 1, x, 0, 1), add(y + 1, x, 0, -1), add(y, x - 1, 3, 1), add(y, x + 1, 3, -1);
      out[y * w + x] = S(g[0] * geo.Rx(x) + g[1] * geo.Ry(y) + g[2]);
    }
}

class DepthToNormalFunction : public torch::autograd::Function<DepthToNormalFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor depth, double fx, double fy, double cx, double cy) {
    const torch::Tensor d = depth.contiguous();
    torch::Tensor normal = torch::zeros({d.size(0), d.size(1), 3}, d.options());
    AT_DISPATCH_FLOATING_TYPES(d.scalar_type(), "DepthToNormal", [&] {
      const DepthNormalGeometry<scalar_t> geo{d.size(0), d.size(1), scalar_t(fx), scalar_t(fy), scalar_t(cx), scalar_t(cy)};
      DepthNormalForward<scalar_t>(geo, d.data_ptr<scalar_t>(), normal.data_ptr<scalar_t>());
    });
    ctx->save_for_backward({d});
    ctx->saved_data["intrinsics"] = std::vector<double>{fx, fy, cx, cy};
    return normal;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const torch::Tensor d = ctx->get_saved_variables()[0];
    const torch::Tensor g = grads[0].contiguous();
    const std::vector<double> k = ctx->saved_data["intrinsics"].toDoubleVector();
    // Written at the interior pixels, the only ones read.
    torch::Tensor ddiff = torch::empty({d.size(0), d.size(1), 6}, d.options());
    torch::Tensor grad_depth = torch::empty_like(d);
    AT_DISPATCH_FLOATING_TYPES(d.scalar_type(), "DepthToNormalBackward", [&] {
      const DepthNormalGeometry<scalar_t> geo{d.size(0), d.size(1), scalar_t(k[0]), scalar_t(k[1]), scalar_t(k[2]),
                                              scalar_t(k[3])};
      DepthNormalBackward<scalar_t>(geo, d.data_ptr<scalar_t>(), g.data_ptr<scalar_t>(), ddiff.data_ptr<scalar_t>(),
                                    grad_depth.data_ptr<scalar_t>());
    });
    return {grad_depth, torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

// mean over pixels of 1 - cos(a, b), cos = a.b / max(|a| |b|, 1e-8) as F.cosine_similarity; a, b
// [..., 3]. d cos / d a = b / D - cos a / |a|^2 above the clamp (D = |a| |b|), b / 1e-8 below.
// scale: d loss / d cos per row (-1 / rows times the incoming gradient).
template <typename S>
void CosineDistanceBackward(const S* ap, const S* bp, int64_t n, S scale, S* dap, S* dbp) {
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    const S* u = ap + 3 * i;
    const S* v = bp + 3 * i;
    const S uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2], vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    const S dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    const S len = std::sqrt(uu) * std::sqrt(vv);
    const bool clamped = !(len > S(kCosineEps));
    const S inv = 1 / (clamped ? S(kCosineEps) : len), cosine = dot * inv;
    for (int j = 0; j < 3; ++j) {
      if (dap) dap[3 * i + j] = scale * (v[j] * inv - (clamped ? S(0) : cosine * u[j] / uu));
      if (dbp) dbp[3 * i + j] = scale * (u[j] * inv - (clamped ? S(0) : cosine * v[j] / vv));
    }
  }
}

// mean |a - b| over all elements as one node: one pass forward, one backward (the torch
// composition, sub, abs and mean, and their backward, took five passes and three temporaries over
// the [H, W, 3] image). Gradient sgn(a - b) / n, 0 where a == b (as abs's backward).
class MeanAbsoluteErrorFunction : public torch::autograd::Function<MeanAbsoluteErrorFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor a_in, torch::Tensor b_in) {
    const torch::Tensor a = a_in.contiguous(), b = b_in.contiguous();
    const int64_t n = a.numel();
    double value = 0;
    AT_DISPATCH_FLOATING_TYPES(a.scalar_type(), "MeanAbsoluteError", [&] {
      const scalar_t* ap = a.data_ptr<scalar_t>();
      const scalar_t* bp = b.data_ptr<scalar_t>();
      value = OrderedSum(n, [&](int64_t i) { return double(std::abs(ap[i] - bp[i])); });
    });
    ctx->save_for_backward({a, b});
    return torch::full({}, value / double(std::max<int64_t>(n, 1)), a.options());
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &a = saved[0], &b = saved[1];
    const int64_t n = a.numel();
    const bool want_a = ctx->needs_input_grad(0), want_b = ctx->needs_input_grad(1);
    torch::Tensor da = torch::empty_like(a);
    AT_DISPATCH_FLOATING_TYPES(a.scalar_type(), "MeanAbsoluteErrorBackward", [&] {
      const scalar_t* ap = a.data_ptr<scalar_t>();
      const scalar_t* bp = b.data_ptr<scalar_t>();
      scalar_t* dp = da.data_ptr<scalar_t>();
      const scalar_t g = scalar_t(grads[0].item<double>() / double(std::max<int64_t>(n, 1)));
      at::parallel_for(0, n, 1 << 14, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) {
          const scalar_t d = ap[i] - bp[i];
          dp[i] = d > 0 ? g : d < 0 ? -g : d * g;  // 0 where a == b; NaN stays NaN
        }
      });
    });
    return {want_a ? da : torch::Tensor(), want_b ? -da : torch::Tensor()};
  }
};

class MeanCosineDistanceFunction : public torch::autograd::Function<MeanCosineDistanceFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor a_in, torch::Tensor b_in) {
    const torch::Tensor a = a_in.contiguous(), b = b_in.contiguous();
    const int64_t n = a.numel() / 3;
    double value = 0;
    AT_DISPATCH_FLOATING_TYPES(a.scalar_type(), "MeanCosineDistance", [&] {
      const scalar_t* ap = a.data_ptr<scalar_t>();
      const scalar_t* bp = b.data_ptr<scalar_t>();
      value = OrderedSum(n, [&](int64_t i) {
        const scalar_t* u = ap + 3 * i;
        const scalar_t* v = bp + 3 * i;
        const scalar_t dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        const scalar_t len = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) *
                             std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        return double(1 - dot / std::max(len, scalar_t(kCosineEps)));
      });
    });
    ctx->save_for_backward({a, b});
    return torch::full({}, value / double(n), a.options());
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &a = saved[0], &b = saved[1];
    const int64_t n = a.numel() / 3;
    const bool want_a = ctx->needs_input_grad(0), want_b = ctx->needs_input_grad(1);
    torch::Tensor da = want_a ? torch::empty_like(a) : torch::Tensor();
    torch::Tensor db = want_b ? torch::empty_like(b) : torch::Tensor();
    AT_DISPATCH_FLOATING_TYPES(a.scalar_type(), "MeanCosineDistanceBackward", [&] {
      CosineDistanceBackward<scalar_t>(a.data_ptr<scalar_t>(), b.data_ptr<scalar_t>(), n,
                                       scalar_t(-grads[0].item<double>() / double(n)),
                                       want_a ? da.data_ptr<scalar_t>() : nullptr, want_b ? db.data_ptr<scalar_t>() : nullptr);
    });
    return {da, db};
  }
};

// Rows of [..., k] divided by their norm: kNormal y = x / (|x|_2 + 1e-5), kSemantic
// y = x / max(|x|_1, 1e-8), as the torch compositions of losses.h. Backward, with D the divisor
// and g the incoming gradient of a row: kNormal dx = g / D - x (g.x) / (D^2 |x|) (the second term
// 0 at |x| = 0, as torch's norm backward); kSemantic dx = g / D - sgn(x) (g.x) / D^2 where
// |x|_1 >= 1e-8 (clamp_min passes the gradient there), g / D elsewhere.
enum class RowNorm { kNormal, kSemantic };

template <typename S>
S RowDivisor(RowNorm kind, const S* x, int64_t k, S* norm) {
  S sum = 0;
  if (kind == RowNorm::kNormal) {
    for (int64_t j = 0; j < k; ++j) sum += x[j] * x[j];
    *norm = std::sqrt(sum);
    return *norm + S(1e-5);
  }
  for (int64_t j = 0; j < k; ++j) sum += std::abs(x[j]);
  *norm = sum;
  return std::max(sum, S(1e-8));
}

template <typename S>
void NormalizeRows(RowNorm kind, const S* xp, int64_t rows, int64_t k, S* yp) {
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < rows; ++i) {
    S norm;
    const S inv = 1 / RowDivisor(kind, xp + i * k, k, &norm);
    for (int64_t j = 0; j < k; ++j) yp[i * k + j] = xp[i * k + j] * inv;
  }
}

template <typename S>
void NormalizeRowsBackward(RowNorm kind, const S* xp, const S* gp, int64_t rows, int64_t k, S* dp) {
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < rows; ++i) {
    const S* xi = xp + i * k;
    const S* gi = gp + i * k;
    S norm;
    const S inv = 1 / RowDivisor(kind, xi, k, &norm);
    S dot = 0;
    for (int64_t j = 0; j < k; ++j) dot += gi[j] * xi[j];
    const bool through_norm = kind == RowNorm::kNormal ? norm > 0 : norm >= S(1e-8);
    const S c = through_norm ? dot * inv * inv * (kind == RowNorm::kNormal ? 1 / norm : S(1)) : S(0);
    for (int64_t j = 0; j < k; ++j) {
      const S along = kind == RowNorm::kNormal ? xi[j] : S((xi[j] > 0) - (xi[j] < 0));
      dp[i * k + j] = gi[j] * inv - c * along;
    }
  }
}

class NormalizeRowsFunction : public torch::autograd::Function<NormalizeRowsFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor input, int64_t kind_index) {
    const torch::Tensor x = input.contiguous();
    const RowNorm kind = static_cast<RowNorm>(kind_index);
    const int64_t k = x.size(-1), rows = k ? x.numel() / k : 0;
    torch::Tensor y = torch::empty_like(x);
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "NormalizeRows", [&] {
      NormalizeRows<scalar_t>(kind, x.data_ptr<scalar_t>(), rows, k, y.data_ptr<scalar_t>());
    });
    ctx->save_for_backward({x});
    ctx->saved_data["kind"] = kind_index;
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const torch::Tensor x = ctx->get_saved_variables()[0], g = grads[0].contiguous();
    const RowNorm kind = static_cast<RowNorm>(ctx->saved_data["kind"].toInt());
    const int64_t k = x.size(-1), rows = k ? x.numel() / k : 0;
    torch::Tensor dx = torch::empty_like(x);
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "NormalizeRowsBackward", [&] {
      NormalizeRowsBackward<scalar_t>(kind, x.data_ptr<scalar_t>(), g.data_ptr<scalar_t>(), rows, k,
                                      dx.data_ptr<scalar_t>());
    });
    return {dx, torch::Tensor()};
  }
};

// torch's abs backward (0 at 0); branch-free, since residual signs are random.
inline double Sign(double v) { return double(v > 0) - double(v < 0); }

constexpr int kMaxDepthLossScales = 30, kDepthMoments = 5 + kMaxDepthLossScales;

// The scale-and-shift invariant depth loss (losses.h) in a few passes over the image, its gradient
// computed in the forward and scaled in the backward (as torch ops: ~40 nodes and full-size
// temporaries). With r = M (s D + t - D_p) and G = dL/dr (the data term's r / sum M plus the
// gradient term's signs), the closed-form (s, t) is differentiated through the normal equations'
// sums: dL/dD_i = M_i (s G_i + 2 A00 D_i + A01 + B0 D_p,i), where A00, A01, B0 are dL/da00,
// dL/da01, dL/db0 through s (a11 and b1 do not depend on D, and dL/dt = 0).
class DepthLossFunction : public torch::autograd::Function<DepthLossFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor depth, torch::Tensor target, torch::Tensor mask,
                               double alpha, int64_t scales) {
    const torch::Tensor d = depth.contiguous(), p = target.contiguous().to(d.scalar_type()),
                        m = mask.to(torch::kBool).contiguous();
    const int64_t h = d.size(0), w = d.size(1);
    torch::Tensor grad = torch::zeros_like(d);
    double value = 0;
    AT_DISPATCH_FLOATING_TYPES(d.scalar_type(), "DepthLoss", [&] {
      value = Evaluate<scalar_t>(d.data_ptr<scalar_t>(), p.data_ptr<scalar_t>(), m.data_ptr<bool>(), h, w, alpha,
                                 int(scales), grad.data_ptr<scalar_t>());
    });
    ctx->save_for_backward({grad});
    return torch::full({}, value, d.options());
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    return {ctx->get_saved_variables()[0] * grads[0], torch::Tensor(), torch::Tensor(), torch::Tensor(),
            torch::Tensor()};
  }

 private:
  // The loss; writes dL/dD into `grad` (left zero where the loss is degenerate).
  template <typename S>
  static double Evaluate(const S* dp, const S* tp, const bool* mp, int64_t h, int64_t w, double alpha, int scales,
                         S* grad) {
    // Sums by rows (OrderedSums' parts). Branch-free where the mask decides (it is random at its
    // edges): a masked-out term adds 0.
    const auto moments = OrderedSums<kDepthMoments>(h, [&](int64_t y) {
      std::array<double, kDepthMoments> a{};  // a00, a01, a11, b0, b1, then each scale's valid grid pixels
      for (int64_t x = 0; x < w; ++x) {
        const int64_t i = y * w + x;
        const double mv = mp[i], dv = dp[i], tv = tp[i];
        a[0] += mv * dv * dv, a[1] += mv * dv, a[2] += mv, a[3] += mv * dv * tv, a[4] += mv * tv;
        for (int k = 0; k < scales; ++k) a[5 + k] += ((y | x) & ((int64_t{1} << k) - 1)) == 0 ? mv : 0.0;
      }
      return a;
    });
    const double a00 = moments[0], a01 = moments[1], a11 = moments[2], b0 = moments[3], b1 = moments[4];
    const double det = a00 * a11 - a01 * a01;
    if (a11 < 2 || std::abs(det) < 1e-12) return 0;
    const double s = (a11 * b0 - a01 * b1) / det, t = (-a01 * b0 + a00 * b1) / det;
    std::vector<double> r(h * w), g(h * w);
    const double data = OrderedSums<1>(h, [&](int64_t y) {
      double sum = 0;
      for (int64_t i = y * w; i < (y + 1) * w; ++i) {
        const double e = s * dp[i] + t - tp[i];
        r[i] = mp[i] ? e : 0.0;
        g[i] = r[i] / a11;
        sum += r[i] * r[i];
      }
      return std::array<double, 1>{sum};
    })[0] / (2 * a11);
    // The gradient term per scale, on the grid of pixels `step` apart: each valid pixel adds its
    // pairs with its right and lower neighbours to the sum, and gathers dL/dr_i of its four pairs
    // into G (each pixel writes only its own G: no two threads write one value).
    double gradient_term = 0;
    for (int k = 0; k < scales; ++k) {
      const double count = moments[5 + k];
      if (count == 0) continue;
      const int64_t step = int64_t{1} << k;
      const double c = alpha / count;
      gradient_term += OrderedSums<1>((h + step - 1) / step, [&](int64_t gy) {
        double sum = 0;
        const int64_t y = gy * step;
        for (int64_t x = 0; x < w; x += step) {
          const int64_t i = y * w + x;
          if (!mp[i]) continue;
          const bool left = x >= step && mp[i - step], right = x + step < w && mp[i + step];
          const bool up = y >= step && mp[i - step * w], down = y + step < h && mp[i + step * w];
          const double dl = r[i] - (left ? r[i - step] : 0.0), dr = (right ? r[i + step] : 0.0) - r[i];
          const double du = r[i] - (up ? r[i - step * w] : 0.0), dd = (down ? r[i + step * w] : 0.0) - r[i];
          sum += double(right) * std::abs(dr) + double(down) * std::abs(dd);
          g[i] += c * (double(left) * Sign(dl) - double(right) * Sign(dr) + double(up) * Sign(du) -
                       double(down) * Sign(dd));
        }
        return std::array<double, 1>{sum};
      })[0] / count;
    }
    // dL/ds = sum G M D. (dL/dt = sum G M is 0: t shifts every valid r alike, the gradient term sees
    // only differences, and the data term is at its minimum in t.)
    const double gs = OrderedSums<1>(h, [&](int64_t y) {
      double sum = 0;
      for (int64_t i = y * w; i < (y + 1) * w; ++i) sum += g[i] * dp[i];
      return std::array<double, 1>{sum};
    })[0];
    const double da00 = gs * (-s * a11 / det), da01 = gs * ((2 * a01 * s - b1) / det), db0 = gs * (a11 / det);
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < h * w; ++i) {
      const S v = S(s * g[i] + 2 * da00 * dp[i] + da01 + db0 * tp[i]);
      grad[i] = mp[i] ? v : S(0);
    }
    return data + alpha * gradient_term;
  }
};

}  // namespace

torch::Tensor NormalizeRenderedNormal(const torch::Tensor& normal_sum) {
  ATLASGS_CHECK(normal_sum.dim() >= 1 && normal_sum.size(-1) == 3, "NormalizeRenderedNormal: normals must be [..., 3]");
  return NormalizeRowsFunction::apply(normal_sum, static_cast<int64_t>(RowNorm::kNormal));
}

torch::Tensor NormalizeRenderedSemantics(const torch::Tensor& semantic_sum) {
  ATLASGS_CHECK(semantic_sum.dim() >= 1, "NormalizeRenderedSemantics: semantics must be [..., K]");
  return NormalizeRowsFunction::apply(semantic_sum, static_cast<int64_t>(RowNorm::kSemantic));
}

torch::Tensor Ssim(const torch::Tensor& image, const torch::Tensor& target) {
  ATLASGS_CHECK(image.dim() == 3 && image.sizes() == target.sizes(), "Ssim: image and target must be [H,W,C] of one size");
  ATLASGS_CHECK(image.scalar_type() == target.scalar_type(), "Ssim: image and target must have one dtype");
  return SsimFunction::apply(image, target);
}

torch::Tensor SemanticLoss(const torch::Tensor& semantics, const torch::Tensor& target_prob,
                           const torch::Tensor& confidence) {
  ATLASGS_CHECK(semantics.dim() >= 1 && semantics.sizes() == target_prob.sizes() &&
                    confidence.numel() * semantics.size(-1) == semantics.numel(),
                "SemanticLoss: semantics and target must have one shape [..., K], confidence one value per pixel");
  ATLASGS_CHECK(!target_prob.requires_grad() && !confidence.requires_grad(),
                "SemanticLoss: the target and the confidence are constants (no gradient)");
  return SemanticLossFunction::apply(semantics, target_prob, confidence);
}

torch::Tensor ScaleShiftInvariantDepthLoss(const torch::Tensor& depth, const torch::Tensor& target,
                                           const torch::Tensor& mask, double alpha, int scales) {
  ATLASGS_CHECK(depth.dim() == 2 && depth.sizes() == target.sizes() && depth.sizes() == mask.sizes(),
                "ScaleShiftInvariantDepthLoss: depth, target and mask must be [H,W] of one size");
  ATLASGS_CHECK(!target.requires_grad() && !mask.requires_grad(),
                "ScaleShiftInvariantDepthLoss: the target and the mask are constants (no gradient)");
  ATLASGS_CHECK(scales >= 1 && scales <= kMaxDepthLossScales, "ScaleShiftInvariantDepthLoss: scales must be in [1, ",
                kMaxDepthLossScales, "], got ", scales);
  return DepthLossFunction::apply(depth, target, mask, alpha, int64_t(scales));
}

torch::Tensor DepthToNormal(const torch::Tensor& depth, const Intrinsics& k) {
  ATLASGS_CHECK(depth.dim() == 2, "DepthToNormal: depth must be [H,W]");
  return DepthToNormalFunction::apply(depth, k.fx, k.fy, k.cx, k.cy);
}

torch::Tensor MeanAbsoluteError(const torch::Tensor& a, const torch::Tensor& b) {
  ATLASGS_CHECK(a.sizes() == b.sizes() && a.scalar_type() == b.scalar_type(),
                "MeanAbsoluteError: a and b must be of one shape and dtype");
  return MeanAbsoluteErrorFunction::apply(a, b);
}

torch::Tensor MeanCosineDistance(const torch::Tensor& a, const torch::Tensor& b) {
  ATLASGS_CHECK(a.sizes() == b.sizes() && a.dim() >= 1 && a.size(-1) == 3 && a.scalar_type() == b.scalar_type(),
                "MeanCosineDistance: a and b must be [..., 3] of one shape and dtype");
  return MeanCosineDistanceFunction::apply(a, b);
}

}  // namespace atlasgs
