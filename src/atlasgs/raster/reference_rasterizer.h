// Brute-force reference of the surfel rasterizer, for tests only: every pixel x every surfel in
// depth order, no tiles, no early stop except the documented thresholds. Written independently of
// the tile kernels (Eigen quaternions, ray-plane intersection by a 3x3 solve instead of the
// homogeneous cross product), sharing only the definitions (constants, support rectangle, order).
#pragma once

#include <cstdint>
#include <vector>

#include "atlasgs/raster/kernels/kernel_types.h"

namespace atlasgs {

// Discrete decisions taken by the forward pass (which surfels each pixel evaluates, which branch,
// clamp, stop and median), hashed per pixel plus one hash of the per-surfel culling decisions.
// Finite-difference tests compare signatures to stay away from non-differentiable switches.
struct RasterSignature {
  std::vector<uint64_t> pixel_hashes;
  uint64_t surfel_hash = 0;
  bool operator==(const RasterSignature& other) const {
    return surfel_hash == other.surfel_hash && pixel_hashes == other.pixel_hashes;
  }
};

template <typename S>
void ReferenceRasterize(const raster_kernels::SurfelInputs<S>& in,
                        const raster_kernels::CameraParams<S>& cam,
                        const raster_kernels::KernelOptions& opt,
                        const raster_kernels::ImageOutputs<S>& out, int32_t* radii,
                        RasterSignature* signature);

extern template void ReferenceRasterize<float>(const raster_kernels::SurfelInputs<float>&,
                                               const raster_kernels::CameraParams<float>&,
                                               const raster_kernels::KernelOptions&,
                                               const raster_kernels::ImageOutputs<float>&, int32_t*,
                                               RasterSignature*);
extern template void ReferenceRasterize<double>(const raster_kernels::SurfelInputs<double>&,
                                                const raster_kernels::CameraParams<double>&,
                                                const raster_kernels::KernelOptions&,
                                                const raster_kernels::ImageOutputs<double>&,
                                                int32_t*, RasterSignature*);

}  // namespace atlasgs
