// The tile kernels compiled with -mavx2 -mfma (see CMakeLists.txt; this file skips the torch
// precompiled header, which is built for the baseline ISA).
#define ATLASGS_RASTER_ISA isa_avx2
#include "atlasgs/raster/kernels/tile_kernels.h"

namespace atlasgs::raster_kernels {

template <typename S>
TileKernels<S> Avx2TileKernels() {
  return {&isa_avx2::ForwardTile<S>, &isa_avx2::BackwardTile<S>, "avx2"};
}
template TileKernels<float> Avx2TileKernels<float>();
template TileKernels<double> Avx2TileKernels<double>();

}  // namespace atlasgs::raster_kernels
