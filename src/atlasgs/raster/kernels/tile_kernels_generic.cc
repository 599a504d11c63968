#include <cstdlib>
#include <cstring>

#include "atlasgs/raster/kernels/tile_kernels.h"

namespace atlasgs::raster_kernels {

template <typename S>
TileKernels<S> GenericTileKernels() {
  return {&isa_generic::ForwardTile<S>, &isa_generic::BackwardTile<S>, "generic"};
}
template TileKernels<float> GenericTileKernels<float>();
template TileKernels<double> GenericTileKernels<double>();

bool CpuHasAvx2() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

bool CpuHasAvx512() {
#if defined(__x86_64__) || defined(__i386__)
  return CpuHasAvx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw");
#else
  return false;
#endif
}

template <typename S>
const TileKernels<S>& BestTileKernels() {
  static const TileKernels<S> kernels = [] {
    const char* cap = std::getenv("ATLASGS_RASTER_ISA");
    const bool generic_only = cap && std::strcmp(cap, "generic") == 0;
    const bool avx2_at_most = generic_only || (cap && std::strcmp(cap, "avx2") == 0);
    if (!avx2_at_most && CpuHasAvx512()) return Avx512TileKernels<S>();
    if (!generic_only && CpuHasAvx2()) return Avx2TileKernels<S>();
    return GenericTileKernels<S>();
  }();
  return kernels;
}
template const TileKernels<float>& BestTileKernels<float>();
template const TileKernels<double>& BestTileKernels<double>();

}  // namespace atlasgs::raster_kernels
