// How the tile kernels walk a splat's support: the ray-plane intersection as an affine function
// of the pixel, and the support's 8-pixel blocks taken two at a time.
#pragma once

#include "atlasgs/raster/kernels/fast_math.h"
#include "atlasgs/raster/kernels/kernel_types.h"

namespace atlasgs::raster_kernels {

inline constexpr int kBlockPixels = 8;  // a block: half a tile row, one SIMD vector

// p = k x l with k = x tw - tu, l = y tw - tv (the homogeneous intersection of the pixel's two
// planes with the splat's) is affine in the pixel (the x y tw x tw term vanishes):
// p = x a + y b + c with a = tv x tw, b = tw x tu, c = tu x tv, so a pixel costs three FMAs per
// component and no per-row set-up.
template <typename S>
struct SplatPlane {
  S a[3], b[3], c[3];
  explicit SplatPlane(const Splat<S>& g) {
    Cross(g.tv, g.tw, a);
    Cross(g.tw, g.tu, b);
    Cross(g.tu, g.tv, c);
  }
};

// Two blocks of a splat's support: tile-local pixel index of each block's first pixel, column and
// row.
struct BlockPair {
  int pa, pb;
  int col_a, col_b;
  int row_a, row_b;
};

// The blocks that meet the support columns [c0, c1] in rows [r0, r1] of a tile, numbered in row
// order. A 16-pixel tile row has two blocks, so a row meets one or two; the numbering is then
// row = r0 + (b >> shift), block column = first + (b & shift).
struct SupportBlocks {
  int first, shift, r0, count;
  SupportBlocks(int c0, int c1, int r0_, int r1)
      : first(c0 / kBlockPixels), shift(c1 / kBlockPixels - c0 / kBlockPixels), r0(r0_),
        count((r1 - r0_ + 1) << shift) {}
  // Blocks b and b + 1; without a block b + 1, the second is `pad` (a block of the scratch that
  // the kernels never treat as in range).
  BlockPair Pair(int b, int tile_size, int pad) const {
    const int ra = r0 + (b >> shift), ca = (first + (b & shift)) * kBlockPixels;
    const int rb = r0 + ((b + 1) >> shift), cb = (first + ((b + 1) & shift)) * kBlockPixels;
    return {ra * tile_size + ca, b + 1 < count ? rb * tile_size + cb : pad, ca, cb, ra, rb};
  }
};

}  // namespace atlasgs::raster_kernels
