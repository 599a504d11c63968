// The tile kernels compiled for AVX-512 (F, VL, DQ, BW; see CMakeLists.txt). The vectors stay 8
// lanes wide, as in the AVX2 build, and so compute the same values; what the build gains is 32
// vector registers instead of 16 (fewer spills of the backward's 27 accumulators and of the
// forward's pair state) and mask registers for the selects.
#define ATLASGS_RASTER_ISA isa_avx512
#include "atlasgs/raster/kernels/tile_kernels.h"

namespace atlasgs::raster_kernels {

template <typename S>
TileKernels<S> Avx512TileKernels() {
  return {&isa_avx512::ForwardTile<S>, &isa_avx512::BackwardTile<S>, "avx512"};
}
template TileKernels<float> Avx512TileKernels<float>();
template TileKernels<double> Avx512TileKernels<double>();

}  // namespace atlasgs::raster_kernels
