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

template <typename S>
const TileKernels<S>& BestTileKernels() {
  static const TileKernels<S> kernels = [] {
    const char* forced = std::getenv("ATLASGS_RASTER_ISA");
    const bool generic = forced && std::strcmp(forced, "generic") == 0;
    return !generic && CpuHasAvx2() ? Avx2TileKernels<S>() : GenericTileKernels<S>();
  }();
  return kernels;
}
template const TileKernels<float>& BestTileKernels<float>();
template const TileKernels<double>& BestTileKernels<double>();

}  // namespace atlasgs::raster_kernels
