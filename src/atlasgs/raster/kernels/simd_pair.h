// Two 8-lane blocks as one value: every operation is issued for both halves back to back. The tile
// kernels are bound by the latency of each pixel's chain (projection, division, exp, blending), and
// the out-of-order window holds about one block's worth of vector operations; interleaving two
// independent blocks in program order keeps both chains moving. (GCC lowers a plain 16-lane vector
// type's comparisons and selects lane by lane without AVX-512, hence the struct.)
#pragma once

#include "atlasgs/raster/kernels/simd.h"

namespace atlasgs::raster_kernels {
inline namespace ATLASGS_RASTER_ISA {
namespace simd {

template <typename S>
struct MaskPair {
  M<S> a, b;
};

template <typename S>
struct Pair {
  V<S> a, b;
};

// Both blocks' lanes from two addresses (each kLanes contiguous values).
template <typename S>
inline Pair<S> Load2(const S* pa, const S* pb) {
  return {Load(pa), Load(pb)};
}
template <typename S>
inline void Store2(S* pa, S* pb, const Pair<S>& v) {
  Store(pa, v.a);
  Store(pb, v.b);
}
template <typename S>
inline Pair<S> Splat2(S x) {
  return {Splat(x), Splat(x)};
}
template <typename S>
inline Pair<S> Select(const MaskPair<S>& m, const Pair<S>& x, const Pair<S>& y) {
  return {m.a ? x.a : y.a, m.b ? x.b : y.b};
}
template <typename S>
inline bool Any(const MaskPair<S>& m) {
  return Any<S>(m.a | m.b);
}
inline Pair<float> Exp(const Pair<float>& x) { return {Exp(x.a), Exp(x.b)}; }
inline Pair<double> Exp(const Pair<double>& x) { return {Exp(x.a), Exp(x.b)}; }
inline Pair<float> Sqrt(const Pair<float>& x) { return {Sqrt(x.a), Sqrt(x.b)}; }
inline Pair<double> Sqrt(const Pair<double>& x) { return {Sqrt(x.a), Sqrt(x.b)}; }

#define ATLASGS_PAIR_ARITH(OP)                                                       \
  template <typename S>                                                              \
  inline Pair<S> operator OP(const Pair<S>& x, const Pair<S>& y) {                   \
    return {x.a OP y.a, x.b OP y.b};                                                 \
  }                                                                                  \
  template <typename S>                                                              \
  inline Pair<S> operator OP(const Pair<S>& x, S y) {                                \
    return {x.a OP y, x.b OP y};                                                     \
  }                                                                                  \
  template <typename S>                                                              \
  inline Pair<S> operator OP(S x, const Pair<S>& y) {                                \
    return {x OP y.a, x OP y.b};                                                     \
  }                                                                                  \
  template <typename S>                                                              \
  inline Pair<S>& operator OP##=(Pair<S>& x, const Pair<S>& y) {                     \
    x.a = x.a OP y.a;                                                                \
    x.b = x.b OP y.b;                                                                \
    return x;                                                                        \
  }
ATLASGS_PAIR_ARITH(+)
ATLASGS_PAIR_ARITH(-)
ATLASGS_PAIR_ARITH(*)
ATLASGS_PAIR_ARITH(/)
#undef ATLASGS_PAIR_ARITH

template <typename S>
inline Pair<S> operator-(const Pair<S>& x) {
  return {-x.a, -x.b};
}

#define ATLASGS_PAIR_COMPARE(OP)                                                     \
  template <typename S>                                                              \
  inline MaskPair<S> operator OP(const Pair<S>& x, const Pair<S>& y) {               \
    return {x.a OP y.a, x.b OP y.b};                                                 \
  }                                                                                  \
  template <typename S>                                                              \
  inline MaskPair<S> operator OP(const Pair<S>& x, S y) {                            \
    return {x.a OP y, x.b OP y};                                                     \
  }
ATLASGS_PAIR_COMPARE(<)
ATLASGS_PAIR_COMPARE(<=)
ATLASGS_PAIR_COMPARE(>)
ATLASGS_PAIR_COMPARE(>=)
ATLASGS_PAIR_COMPARE(==)
ATLASGS_PAIR_COMPARE(!=)
#undef ATLASGS_PAIR_COMPARE

template <typename S>
inline MaskPair<S> operator&(const MaskPair<S>& x, const MaskPair<S>& y) {
  return {x.a & y.a, x.b & y.b};
}
template <typename S>
inline MaskPair<S> operator|(const MaskPair<S>& x, const MaskPair<S>& y) {
  return {x.a | y.a, x.b | y.b};
}
template <typename S>
inline MaskPair<S> operator~(const MaskPair<S>& x) {
  return {~x.a, ~x.b};
}

}  // namespace simd
}  // namespace ATLASGS_RASTER_ISA
}  // namespace atlasgs::raster_kernels
