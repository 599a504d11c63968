// Small math helpers for the rasterizer kernels: a branch-free exp that the compiler can
// vectorise (std::exp on float is a libm call that blocks vectorisation), and 3-vector ops.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace atlasgs::raster_kernels {

// exp(x) for x <= 0 (the rasterizer only needs exp(-rho/2)); Cephes-style range reduction
// x = n ln2 + r, |r| <= ln2/2, degree-7 polynomial, 2^n from the exponent bits. Relative error
// about 2 ulp for float; flushes to 0 below -87. NaN propagates (as NaN or garbage that every
// later comparison rejects: callers mask invalid lanes explicitly).
//
// Written for latency, because the tile kernels wait on it (the exp is the longest chain of a
// pixel's evaluation): n = round(x / ln2) by adding 1.5 2^23, which leaves n in the low mantissa
// bits (no float-int-float conversions), and the polynomial by Estrin's scheme (depth 4 instead
// of Horner's 7). One template for the scalar (F = float, I = int32_t) and the SIMD kernels (GCC
// vectors of both), so that they agree bit for bit.
template <typename F, typename I>
inline F ExpOfNonPositive(F x) {
  constexpr float kRoundMagic = 12582912.0f;  // 1.5 * 2^23
  x = x < -87.0f ? F{} - 87.0f : x;
  const F shifted = x * 1.44269504088896341f + kRoundMagic;
  const F nf = shifted - kRoundMagic;
  F r = x - nf * 0.693359375f;
  r = r - nf * -2.12194440e-4f;
  const F r2 = r * r, r4 = r2 * r2;
  const F lo = 5.0000001201e-1f + r * 1.6666665459e-1f;
  const F mid = 4.1665795894e-2f + r * 8.3334519073e-3f;
  const F hi = 1.3981999507e-3f + r * 1.9875691500e-4f;
  const F p = (lo + r2 * mid) + r4 * hi;
  I bits;
  std::memcpy(&bits, &shifted, sizeof(bits));
  bits = (bits + 127) << 23;  // the low bits hold n; the magic's own bits shift out
  F scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return (p * r2 + (r + 1.0f)) * scale;
}
inline float KernelExp(float x) { return ExpOfNonPositive<float, int32_t>(x); }
inline double KernelExp(double x) { return std::exp(x); }

template <typename S>
inline void Cross(const S a[3], const S b[3], S out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

template <typename S>
inline S Dot3(const S a[3], const S b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// y = M x and y = M^T x for a row-major 3x3 matrix.
template <typename S>
inline void MatVec3(const S m[9], const S x[3], S y[3]) {
  for (int r = 0; r < 3; ++r) y[r] = m[3 * r] * x[0] + m[3 * r + 1] * x[1] + m[3 * r + 2] * x[2];
}
template <typename S>
inline void MatTVec3(const S m[9], const S x[3], S y[3]) {
  for (int c = 0; c < 3; ++c) y[c] = m[c] * x[0] + m[3 + c] * x[1] + m[6 + c] * x[2];
}

}  // namespace atlasgs::raster_kernels
