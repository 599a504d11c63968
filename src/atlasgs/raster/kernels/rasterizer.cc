#include "atlasgs/raster/kernels/rasterizer.h"

#include "atlasgs/raster/kernels/tile_kernels.h"
#include "atlasgs/util/cpu_dispatch.h"

#include <omp.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <utility>

namespace atlasgs::raster_kernels {
namespace {

// Stable LSD radix sort of `ids` by the float32 key bits (keys are > 0, so the bit pattern is
// monotone). ~10x faster than std::sort for 1e5 keys.
void RadixSortByKey(std::vector<uint32_t>& keys, std::vector<int32_t>& ids,
                    std::vector<uint32_t>& keys_tmp, std::vector<int32_t>& ids_tmp) {
  const size_t n = keys.size();
  keys_tmp.resize(n);
  ids_tmp.resize(n);
  for (int shift = 0; shift < 32; shift += 8) {
    size_t count[257] = {0};
    for (size_t i = 0; i < n; ++i) ++count[((keys[i] >> shift) & 0xFF) + 1];
    if (count[1] == n) continue;  // all equal in this byte
    for (int b = 0; b < 256; ++b) count[b + 1] += count[b];
    for (size_t i = 0; i < n; ++i) {
      const size_t dst = count[(keys[i] >> shift) & 0xFF]++;
      keys_tmp[dst] = keys[i];
      ids_tmp[dst] = ids[i];
    }
    keys.swap(keys_tmp);
    ids.swap(ids_tmp);
  }
}

// Thread t's contiguous share [begin, end) of n items split among nt threads.
std::pair<int64_t, int64_t> ThreadShare(int64_t n, int64_t t, int64_t nt) { return {n * t / nt, n * (t + 1) / nt}; }

// Projects surfels [begin, end) and writes the sort key of each visible one; returns how many are
// visible. Compiled for x86-64-v3 too, with ProjectSurfel inlined (flatten): its double-precision
// chain is latency-bound, and FMA, roundsd and an inlined sqrt shorten it (3.6 instead of 4.6 ms
// for 100k surfels with 2 threads).
template <typename S>
ATLASGS_CPU_CLONES __attribute__((flatten)) int64_t ProjectRange(const SurfelInputs<S>& in, int64_t begin,
                                                               int64_t end, const CameraParams<double>& cam,
                                                               const KernelOptions& opt, Splat<S>* splats,
                                                               SurfelGeometry* geo, uint8_t* visible,
                                                               uint32_t* keys, int32_t* radii) {
  int64_t count = 0;
  for (int64_t i = begin; i < end; ++i) {
    visible[i] = ProjectSurfel(in, i, cam, opt, &splats[i], &geo[i]) ? 1 : 0;
    if (radii) radii[i] = visible[i] ? splats[i].radius : 0;
    if (!visible[i]) continue;
    const float key = SortKey(splats[i].depth);
    std::memcpy(&keys[i], &key, 4);
    ++count;
  }
  return count;
}

// The backward of the projection for surfels [begin, end) in input order; culled surfels
// (compact_index -1) get zero gradients. It reads each surfel's geometry (input order, streamed)
// and its reduced gradient (depth order, prefetched), not its splat: a gather of the splats'
// second cache lines stalled this pass (5.0 instead of 1.7 ms for 100k surfels with 2 threads).
template <typename S>
ATLASGS_CPU_CLONES __attribute__((flatten)) void FinishRange(const CameraParams<double>& cam, int64_t begin,
                                                           int64_t end, const int32_t* compact_index,
                                                           const SurfelGeometry* geo, const S* reduced,
                                                           const SurfelGrads<S>& out) {
  for (int64_t i = begin; i < end; ++i) {
    const int64_t k = compact_index[i];
    if (i + 16 < end) {  // the reduced gradients are in depth order: hide the gather latency
      const int64_t ahead = compact_index[i + 16];
      if (ahead >= 0) {
        __builtin_prefetch(reduced + ahead * SplatGrad::kSize);
        __builtin_prefetch(reduced + ahead * SplatGrad::kSize + 16);
      }
    }
    if (k < 0) {
      auto zero = [i](S* p, int channels) {
        if (p) std::fill(p + i * channels, p + (i + 1) * channels, S(0));
      };
      zero(out.means, 3);
      zero(out.scales, 2);
      zero(out.quats, 4);
      zero(out.opacities, 1);
      zero(out.colors, 3);
      zero(out.semantics, kNumSemantics);
      zero(out.grad2d, 2);
      continue;
    }
    ProjectSurfelBackward(cam, i, geo[i], reduced + k * SplatGrad::kSize, out);
  }
}

}  // namespace

template <typename S>
int TileRasterizer<S>::NumThreads() const {
  return opt_.num_threads > 0 ? opt_.num_threads : omp_get_max_threads();
}

template <typename S>
int64_t TileRasterizer<S>::StateBytes() const {
  return int64_t(splats_.size()) * sizeof(Splat<S>) + int64_t(all_geometry_.size()) * sizeof(SurfelGeometry) +
         int64_t(tile_offsets_.size()) * 8 + int64_t(tile_lists_.size()) * 4 +
         int64_t(final_t_.size()) * (3 * sizeof(S) + 8);
}

template <typename S>
void TileRasterizer<S>::Forward(const SurfelInputs<S>& in, const CameraParams<S>& cam,
                                const KernelOptions& opt, const ImageOutputs<S>& out,
                                int32_t* radii) {
  num_surfels_ = in.count;
  cam_ = cam;
  cam_double_ = ToDoubleCamera(cam);
  opt_ = opt;
  const int threads = NumThreads();
  const int64_t n = in.count;
  const int64_t num_pixels = int64_t(cam.width) * cam.height;
  tiles_x_ = (cam.width + kTileSize - 1) / kTileSize;
  tiles_y_ = (cam.height + kTileSize - 1) / kTileSize;
  const int num_tiles = tiles_x_ * tiles_y_;

  // 1. Project every surfel, then keep the visible ones in depth order. Parallel: each thread
  // projects a contiguous range, then writes its visible surfels after those of the threads before
  // it, so that the order is the input order for any thread count.
  all_splats_.resize(n);
  all_geometry_.resize(n);
  visible_.resize(n);
  all_keys_.resize(n);
  compact_index_.resize(n);
  range_offsets_.assign(threads + 1, 0);
#pragma omp parallel num_threads(threads)
  {
    const int64_t nt = omp_get_num_threads(), t = omp_get_thread_num();
    const auto [begin, end] = ThreadShare(n, t, nt);
    range_offsets_[t + 1] = ProjectRange(in, begin, end, cam_double_, opt, all_splats_.data(), all_geometry_.data(),
                                         visible_.data(), all_keys_.data(), radii);
#pragma omp barrier
#pragma omp single
    {
      for (int64_t u = 0; u < nt; ++u) range_offsets_[u + 1] += range_offsets_[u];
      keys_.resize(range_offsets_[nt]);
      order_.resize(range_offsets_[nt]);
    }
    int64_t o = range_offsets_[t];
    for (int64_t i = begin; i < end; ++i) {
      if (!visible_[i]) {
        compact_index_[i] = -1;  // the visible ones get their position after the sort
        continue;
      }
      keys_[o] = all_keys_[i];
      order_[o++] = static_cast<int32_t>(i);
    }
  }
  RadixSortByKey(keys_, order_, keys_tmp_, order_tmp_);
  const int64_t num_visible = int64_t(order_.size());
  splats_.resize(num_visible);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int64_t k = 0; k < num_visible; ++k) {
    if (k + 8 < num_visible) {  // a gather in depth order; a splat spans two or three cache lines
      const char* ahead = reinterpret_cast<const char*>(&all_splats_[order_[k + 8]]);
      __builtin_prefetch(ahead);
      __builtin_prefetch(ahead + 64);
      __builtin_prefetch(ahead + sizeof(Splat<S>) - 1);
    }
    splats_[k] = all_splats_[order_[k]];
    compact_index_[order_[k]] = int32_t(k);
  }

  // 2. Bin (splat, tile) pairs with a counting sort; lists stay in depth order. Parallel: each
  // thread counts, then fills, a contiguous range of splats; per tile, thread t's entries follow
  // those of threads < t, so the order is the same for any thread count.
  const int bin_threads = int(std::max<int64_t>(1, std::min<int64_t>(threads, num_visible / 4096 + 1)));
  cursor_.assign(size_t(bin_threads) * num_tiles, 0);
#pragma omp parallel num_threads(bin_threads)
  {
    const int t = omp_get_thread_num();
    int64_t* count = cursor_.data() + int64_t(t) * num_tiles;
    const auto [k0, k1] = ThreadShare(num_visible, t, bin_threads);
    for (int64_t k = k0; k < k1; ++k) {
      const Splat<S>& s = splats_[k];
      for (int ty = s.y0 / kTileSize; ty <= s.y1 / kTileSize; ++ty)
        for (int tx = s.x0 / kTileSize; tx <= s.x1 / kTileSize; ++tx) ++count[ty * tiles_x_ + tx];
    }
#pragma omp barrier
#pragma omp single
    {
      tile_offsets_.assign(num_tiles + 1, 0);
      int64_t total = 0;
      for (int tile = 0; tile < num_tiles; ++tile) {
        tile_offsets_[tile] = total;
        for (int u = 0; u < bin_threads; ++u) {
          int64_t& c = cursor_[int64_t(u) * num_tiles + tile];
          const int64_t n_here = c;
          c = total;  // becomes thread u's write cursor for this tile
          total += n_here;
        }
      }
      tile_offsets_[num_tiles] = total;
      tile_lists_.resize(total);
      // Splat k's pairs, in the order its tiles are visited below, for the backward's reduction.
      splat_pair_offsets_.resize(num_visible + 1);
      splat_pair_offsets_[0] = 0;
      for (int64_t k = 0; k < num_visible; ++k) {
        const Splat<S>& s = splats_[k];
        splat_pair_offsets_[k + 1] = splat_pair_offsets_[k] + int64_t(s.x1 / kTileSize - s.x0 / kTileSize + 1) *
                                                                  (s.y1 / kTileSize - s.y0 / kTileSize + 1);
      }
      pair_positions_.resize(total);
    }
    for (int64_t k = k0; k < k1; ++k) {
      const Splat<S>& s = splats_[k];
      int64_t j = splat_pair_offsets_[k];
      for (int ty = s.y0 / kTileSize; ty <= s.y1 / kTileSize; ++ty)
        for (int tx = s.x0 / kTileSize; tx <= s.x1 / kTileSize; ++tx) {
          const int64_t pos = count[ty * tiles_x_ + tx]++;
          tile_lists_[pos] = static_cast<int32_t>(k);
          pair_positions_[j++] = pos;
        }
    }
  }

  // 3. Blend every tile.
  final_t_.resize(num_pixels);
  m1_.resize(num_pixels);
  m2_.resize(num_pixels);
  last_.resize(num_pixels);
  median_.resize(num_pixels);
  const PixelState<S> state{final_t_.data(), m1_.data(), m2_.data(), last_.data(), median_.data()};
  forward_scratch_.resize(threads);
  std::vector<ForwardTileScratch<S>>& scratch = forward_scratch_;
  const TileKernels<S>& kernels = BestTileKernels<S>();
  int64_t evals = 0;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) reduction(+ : evals)
  for (int t = 0; t < num_tiles; ++t) {
    const int64_t begin = tile_offsets_[t], end = tile_offsets_[t + 1];
    evals += kernels.forward(splats_.data(), tile_lists_.data() + begin, int(end - begin), t % tiles_x_,
                         t / tiles_x_, cam, opt, scratch[omp_get_thread_num()], out, state);
  }
  forward_stats_ = {num_visible, int64_t(tile_lists_.size()), evals};
}

template <typename S>
void TileRasterizer<S>::Backward(const ImageGrads<S>& grads, const SurfelGrads<S>& out) {
  const int threads = NumThreads();
  const int64_t n = num_surfels_;
  const int64_t num_visible = int64_t(splats_.size());
  const int num_tiles = tiles_x_ * tiles_y_;
  const PixelState<S> state{final_t_.data(), m1_.data(), m2_.data(), last_.data(), median_.data()};
  // Per-pair accumulators: the tile kernel writes one SplatGrad row per (tile, splat) pair, at the
  // pair's position in tile_lists_; no atomics, and the reduction below sums each splat's pairs in a
  // fixed order, so the result does not depend on the thread count or the schedule.
  const int64_t num_pairs = int64_t(tile_lists_.size());
  acc_.resize(size_t(num_pairs) * SplatGrad::kSize);
  backward_scratch_.resize(threads);
  const TileKernels<S>& kernels = BestTileKernels<S>();
  int64_t evals = 0;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) reduction(+ : evals)
  for (int t = 0; t < num_tiles; ++t) {
    const int64_t begin = tile_offsets_[t], end = tile_offsets_[t + 1];
    evals += kernels.backward(splats_.data(), tile_lists_.data() + begin, int(end - begin), t % tiles_x_,
                              t / tiles_x_, cam_, opt_, state, grads, backward_scratch_[omp_get_thread_num()],
                              acc_.data() + begin * SplatGrad::kSize);
  }
  // Reduce the pairs of each surfel in depth order: consecutive surfels' rows are adjacent within
  // each tile's block, so this pass streams through acc_. (Reducing each surfel's pairs inside
  // FinishRange instead, in input order, saves this pass's output but gathers acc_'s rows at
  // random: the backward was 2-3 ms slower on `bench train`.)
  reduced_.resize(size_t(num_visible) * SplatGrad::kSize);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int64_t k = 0; k < num_visible; ++k) {
    S g[SplatGrad::kSize] = {};
    for (int64_t j = splat_pair_offsets_[k]; j < splat_pair_offsets_[k + 1]; ++j) {
      const S* row = acc_.data() + pair_positions_[j] * SplatGrad::kSize;
      for (int c = 0; c < SplatGrad::kSize; ++c) g[c] += row[c];
    }
    std::copy(g, g + SplatGrad::kSize, reduced_.data() + k * SplatGrad::kSize);
  }
  // Finish each surfel in input order (sequential access to its geometry and to the outputs);
  // culled surfels get zero gradients.
#pragma omp parallel num_threads(threads)
  {
    const auto [begin, end] = ThreadShare(n, omp_get_thread_num(), omp_get_num_threads());
    FinishRange(cam_double_, begin, end, compact_index_.data(), all_geometry_.data(), reduced_.data(), out);
  }
  backward_stats_ = {num_visible, int64_t(tile_lists_.size()), evals};
}

template class TileRasterizer<float>;
template class TileRasterizer<double>;

}  // namespace atlasgs::raster_kernels
