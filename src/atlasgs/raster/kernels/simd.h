// 8-lane SIMD helpers on GCC/Clang vector extensions: the tile kernels process a block of 4x2
// pixels (support_blocks.h) per operation, two such blocks at a time (simd_pair.h). The compiler
// lowers them to whatever the target ISA has (2 x SSE2 for float by default, 1 x AVX2 with
// -mavx2), so the same source serves every build; results depend on the lowering only through
// FMA contraction (rounding level).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "atlasgs/raster/kernels/fast_math.h"

#if defined(__AVX__)
#include <immintrin.h>
#endif

#ifndef ATLASGS_RASTER_ISA
#define ATLASGS_RASTER_ISA isa_generic
#endif

namespace atlasgs::raster_kernels {
// The tile kernels are compiled once per instruction set (see tile_kernels_avx2.cc); the inline
// namespace gives each build its own symbols.
inline namespace ATLASGS_RASTER_ISA {
namespace simd {

inline constexpr int kLanes = 8;

template <typename S>
struct Types;
template <>
struct Types<float> {
  typedef float V __attribute__((vector_size(32)));
  typedef int32_t M __attribute__((vector_size(32)));
};
template <>
struct Types<double> {
  typedef double V __attribute__((vector_size(64)));
  typedef int64_t M __attribute__((vector_size(64)));
};

template <typename S>
using V = typename Types<S>::V;
template <typename S>
using M = typename Types<S>::M;

template <typename S>
inline V<S> Load(const S* p) {
  V<S> v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
template <typename S>
inline void Store(S* p, const V<S>& v) {
  std::memcpy(p, &v, sizeof(v));
}
template <typename S>
inline V<S> Splat(S x) {
  return V<S>{} + x;
}
// Lane i: a[2i] + a[2i+1] for i < 2, b[...] for 2 <= i < 4, the same for the upper four lanes
// (the order of x86's horizontal add, which GCC emits for it with AVX).
template <typename S>
inline V<S> PairwiseAdd(const V<S>& a, const V<S>& b) {
  return __builtin_shufflevector(a, b, 0, 2, 8, 10, 4, 6, 12, 14) +
         __builtin_shufflevector(a, b, 1, 3, 9, 11, 5, 7, 13, 15);
}
// Lane i: the sum of v[i]'s lanes, for eight vectors at once: a transposing add tree of 10
// operations instead of eight serial chains of seven adds (and their lane extracts).
template <typename S>
inline V<S> SumEach(const V<S>* const v[kLanes]) {
  const V<S> low = PairwiseAdd<S>(PairwiseAdd<S>(*v[0], *v[1]), PairwiseAdd<S>(*v[2], *v[3]));
  const V<S> high = PairwiseAdd<S>(PairwiseAdd<S>(*v[4], *v[5]), PairwiseAdd<S>(*v[6], *v[7]));
  return __builtin_shufflevector(low, high, 0, 1, 2, 3, 8, 9, 10, 11) +
         __builtin_shufflevector(low, high, 4, 5, 6, 7, 12, 13, 14, 15);
}
// Masks are all-ones or all-zeros per lane, so the sign bits decide. With AVX one movemask
// instead of the eight lane extracts GCC makes of a loop over the lanes.
template <typename S>
inline bool Any(const M<S>& m) {
#if defined(__AVX__)
  if constexpr (sizeof(M<S>) == 32) {
    __m256 bits;
    std::memcpy(&bits, &m, sizeof(bits));
    return _mm256_movemask_ps(bits) != 0;
  }
#endif
  for (int i = 0; i < kLanes; ++i)
    if (m[i]) return true;
  return false;
}

// Lane-wise square root, x >= 0.
inline V<float> Sqrt(V<float> x) {
#if defined(__AVX__)
  __m256 v;
  std::memcpy(&v, &x, sizeof(v));
  v = _mm256_sqrt_ps(v);
  std::memcpy(&x, &v, sizeof(x));
#else
  for (int i = 0; i < kLanes; ++i) x[i] = std::sqrt(x[i]);
#endif
  return x;
}
inline V<double> Sqrt(V<double> x) {
  for (int i = 0; i < kLanes; ++i) x[i] = std::sqrt(x[i]);
  return x;
}

// exp(x) for x <= 0, lane-wise; the float version is the same template as KernelExp(float), so
// scalar and vector code agree bit for bit; double uses std::exp (tests only).
inline V<float> Exp(V<float> x) { return ExpOfNonPositive<V<float>, M<float>>(x); }
inline V<double> Exp(V<double> x) {
  for (int i = 0; i < kLanes; ++i) x[i] = std::exp(x[i]);
  return x;
}

}  // namespace simd
}  // namespace ATLASGS_RASTER_ISA
}  // namespace atlasgs::raster_kernels
