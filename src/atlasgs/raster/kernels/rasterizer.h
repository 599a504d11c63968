// Tile-based CPU rasterizer for 2D Gaussian surfels: project, bin (surfel, tile) pairs in depth
// order, blend each 16x16 tile front to back (OpenMP over tiles); the backward walks the same
// lists back to front, writes one gradient row per (tile, surfel) pair (no atomics) and reduces the
// pairs of each surfel in a fixed order (deterministic for any thread count).
#pragma once

#include <cstdint>
#include <vector>

#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/raster/kernels/project.h"
#include "atlasgs/raster/kernels/tile_backward.h"
#include "atlasgs/raster/kernels/tile_forward.h"

namespace atlasgs::raster_kernels {

// Order of the visible surfels: ascending float32 centre depth, ties by input index (the
// reference's radix-sort key is the float32 depth).
template <typename S>
inline float SortKey(S depth) {
  return static_cast<float>(depth);
}

template <typename S>
CameraParams<double> ToDoubleCamera(const CameraParams<S>& c) {
  CameraParams<double> d;
  d.width = c.width, d.height = c.height;
  d.fx = c.fx, d.fy = c.fy, d.cx = c.cx, d.cy = c.cy;
  for (int k = 0; k < 9; ++k) d.rotation[k] = c.rotation[k];
  for (int k = 0; k < 3; ++k) d.translation[k] = c.translation[k], d.background[k] = c.background[k];
  return d;
}

template <typename S>
class TileRasterizer {
 public:
  // Renders `in` into `out` and keeps what Backward needs (it does not keep `in`). radii [N]
  // (may be null): the reference's screen radius, 0 for culled surfels.
  void Forward(const SurfelInputs<S>& in, const CameraParams<S>& cam, const KernelOptions& opt,
               const ImageOutputs<S>& out, int32_t* radii);
  // Gradients of the inputs of the last Forward. Overwrites every array in `out` (size N).
  void Backward(const ImageGrads<S>& grads, const SurfelGrads<S>& out);

  const RasterStats& forward_stats() const { return forward_stats_; }
  const RasterStats& backward_stats() const { return backward_stats_; }
  int64_t num_surfels() const { return num_surfels_; }
  // Approximate bytes held between Forward and Backward.
  int64_t StateBytes() const;

 private:
  int NumThreads() const;

  int64_t num_surfels_ = 0;
  CameraParams<S> cam_;
  CameraParams<double> cam_double_;  // for the (double) per-surfel preprocessing
  KernelOptions opt_;
  int tiles_x_ = 0, tiles_y_ = 0;
  std::vector<Splat<S>> splats_;             // visible surfels, in depth order
  std::vector<int64_t> tile_offsets_;        // [tiles + 1] into tile_lists_
  std::vector<int32_t> tile_lists_;          // splat indices (ascending = front to back)
  std::vector<int64_t> splat_pair_offsets_;  // [visible + 1] into pair_positions_
  std::vector<int64_t> pair_positions_;      // per splat: positions of its pairs in tile_lists_
  std::vector<S> final_t_, m1_, m2_;
  std::vector<int32_t> last_, median_;
  RasterStats forward_stats_, backward_stats_;
  // Work buffers, kept between calls so that steady-state rendering allocates (and page-faults)
  // nothing.
  std::vector<Splat<S>> all_splats_;
  std::vector<SurfelGeometry> all_geometry_;  // by input index (not compacted: it is large)
  std::vector<uint8_t> visible_;
  std::vector<uint32_t> all_keys_;      // by input index: the sort key (visible surfels only)
  std::vector<int64_t> range_offsets_;  // [threads + 1]: visible surfels before each thread's range
  std::vector<int32_t> compact_index_;  // by input index: position in splats_, -1 if culled
  std::vector<uint32_t> keys_, keys_tmp_;
  std::vector<int32_t> order_, order_tmp_;
  std::vector<int64_t> cursor_;
  std::vector<S> acc_;      // [pairs, SplatGrad::kSize]
  std::vector<S> reduced_;  // [visible, SplatGrad::kSize]
  std::vector<ForwardTileScratch<S>> forward_scratch_;
  std::vector<BackwardTileScratch<S>> backward_scratch_;
};

extern template class TileRasterizer<float>;
extern template class TileRasterizer<double>;

}  // namespace atlasgs::raster_kernels
