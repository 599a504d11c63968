// Instruction-set dispatch for the tile kernels: the same source (tile_forward.h,
// tile_backward.h) is compiled for baseline x86-64, for AVX2+FMA and for AVX-512; BestTileKernels()
// picks the best one the CPU supports, at most the one ATLASGS_RASTER_ISA names (generic, avx2).
// They agree to rounding: the AVX2 build contracts a * b + c into FMAs (GCC's default for C++),
// nothing is reassociated; the AVX-512 build uses the same 8-lane vectors and FMAs as the AVX2 one.
#pragma once

#include <cstdint>

#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/raster/kernels/tile_backward.h"
#include "atlasgs/raster/kernels/tile_forward.h"

namespace atlasgs::raster_kernels {

template <typename S>
struct TileKernels {
  int64_t (*forward)(const Splat<S>*, const int32_t*, int, int, int, const CameraParams<S>&,
                     const KernelOptions&, ForwardTileScratch<S>&, const ImageOutputs<S>&,
                     const PixelState<S>&) = nullptr;
  int64_t (*backward)(const Splat<S>*, const int32_t*, int, int, int, const CameraParams<S>&,
                      const KernelOptions&, const PixelState<S>&, const ImageGrads<S>&,
                      BackwardTileScratch<S>&, S*) = nullptr;
  const char* isa = "";
};

template <typename S>
TileKernels<S> GenericTileKernels();
template <typename S>
TileKernels<S> Avx2TileKernels();  // only call when the CPU has AVX2 and FMA
template <typename S>
TileKernels<S> Avx512TileKernels();  // only call when CpuHasAvx512()
bool CpuHasAvx2();
bool CpuHasAvx512();  // AVX-512 F, VL, DQ and BW besides AVX2 and FMA
template <typename S>
const TileKernels<S>& BestTileKernels();

}  // namespace atlasgs::raster_kernels
