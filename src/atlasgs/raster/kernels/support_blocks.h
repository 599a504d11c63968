// How the tile kernels walk a splat's support: the ray-plane intersection as an affine function
// of the pixel, the tile scratch's layout in blocks of 4x2 pixels (one SIMD vector each), and the
// support's blocks taken two at a time.
#pragma once

#include "atlasgs/raster/kernels/fast_math.h"
#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/raster/kernels/simd_pair.h"

namespace atlasgs::raster_kernels {

// A block is 4 columns x 2 rows: a splat's support is mostly 5-15 pixels wide, and a 4x2 block
// wastes fewer lanes at its edges than half a tile row (8x1) does (17 % fewer blocks per
// forward on `bench raster`).
inline constexpr int kBlockCols = 4, kBlockRows = 2, kBlockPixels = kBlockCols * kBlockRows;
static_assert(kTileSize % kBlockCols == 0 && kTileSize % kBlockRows == 0, "blocks tile the tile");
inline constexpr int kTileBlocks = kTilePixels / kBlockPixels;

// Index of the tile pixel (row r, column c) in the scratch planes: blocks of 8 consecutive values
// (two rows of 4), the blocks in row-major order.
constexpr int PlaneIndex(int r, int c) {
  return (r / kBlockRows) * (kBlockRows * kTileSize) + (c / kBlockCols) * kBlockPixels +
         (r % kBlockRows) * kBlockCols + c % kBlockCols;
}
constexpr int PlaneRow(int p) {
  return (p / (kBlockRows * kTileSize)) * kBlockRows + (p % kBlockPixels) / kBlockCols;
}
constexpr int PlaneCol(int p) {
  return ((p % (kBlockRows * kTileSize)) / kBlockPixels) * kBlockCols + p % kBlockCols;
}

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

// Two blocks of a splat's support: each block's first value in the scratch planes, and its first
// row and column in the tile.
struct BlockPair {
  int pa, pb;
  int row_a, row_b;
  int col_a, col_b;
};

// The blocks that meet the support rectangle (columns [c0, c1], rows [r0, r1] of a tile), in
// row-major order, handed out two at a time; without a second block, the second is the pad (the
// kTilePixels values after the tile's, which the kernels never treat as in range).
class SupportBlocks {
 public:
  SupportBlocks(int c0, int c1, int r0, int r1)
      : first_(c0 / kBlockCols), end_(c1 / kBlockCols + 1), q_(first_), band_(r0 / kBlockRows),
        left_((r1 / kBlockRows - r0 / kBlockRows + 1) * (end_ - first_)) {}
  bool Done() const { return left_ <= 0; }
  BlockPair NextPair() {
    BlockPair at;
    at.row_a = band_ * kBlockRows, at.col_a = q_ * kBlockCols;
    at.pa = PlaneIndex(at.row_a, at.col_a);
    Advance();
    if (left_ > 0) {
      at.row_b = band_ * kBlockRows, at.col_b = q_ * kBlockCols;
      at.pb = PlaneIndex(at.row_b, at.col_b);
      Advance();
    } else {
      at.row_b = at.row_a, at.col_b = at.col_a, at.pb = kTilePixels;
    }
    return at;
  }

 private:
  void Advance() {
    --left_;
    if (++q_ == end_) q_ = first_, ++band_;
  }
  int first_, end_;  // block columns of the support
  int q_, band_;     // the next block's column and row band
  int left_;         // blocks not yet handed out
};

inline namespace ATLASGS_RASTER_ISA {

// Pixel centres of a block pair's lanes relative to the splat origin, and the lanes inside the
// support rectangle (a block reaches up to 3 columns and a row beyond it).
template <typename S>
struct BlockLanes {
  simd::Pair<S> x, y;
  simd::MaskPair<S> in_support;
};

// The lanes of every block of one splat's support in a tile, from per-column and per-row-band
// tables made once per splat: a block's x and its columns' part of the support test depend only on
// its column, y and the rows' part only on its band.
template <typename S>
class SupportLanes {
 public:
  SupportLanes(int ox, int oy, int origin_x, int origin_y, int c0, int c1, int r0, int r1) {
    using VV = simd::V<S>;
    MV lane_col, lane_row;
    for (int i = 0; i < kBlockPixels; ++i) lane_col[i] = i % kBlockCols, lane_row[i] = i / kBlockCols;
    const VV col_f = __builtin_convertvector(lane_col, VV) + S(0.5);
    const VV row_f = __builtin_convertvector(lane_row, VV) + S(0.5);
    for (int q = c0 / kBlockCols; q <= c1 / kBlockCols; ++q) {
      const int col = q * kBlockCols;
      const MV c = lane_col + col;
      x_[q] = col_f + S(ox + col - origin_x);
      cols_in_[q] = (c >= c0) & (c <= c1);
    }
    for (int band = r0 / kBlockRows; band <= r1 / kBlockRows; ++band) {
      const int row = band * kBlockRows;
      const MV r = lane_row + row;
      y_[band] = row_f + S(oy + row - origin_y);
      rows_in_[band] = (r >= r0) & (r <= r1);
    }
  }
  BlockLanes<S> Of(const BlockPair& at) const {
    const int qa = at.col_a / kBlockCols, qb = at.col_b / kBlockCols;
    const int ba = at.row_a / kBlockRows, bb = at.row_b / kBlockRows;
    return {{x_[qa], x_[qb]}, {y_[ba], y_[bb]}, {cols_in_[qa] & rows_in_[ba], cols_in_[qb] & rows_in_[bb]}};
  }

 private:
  using MV = simd::M<S>;
  simd::V<S> x_[kTileSize / kBlockCols], y_[kTileSize / kBlockRows];
  MV cols_in_[kTileSize / kBlockCols], rows_in_[kTileSize / kBlockRows];
};

// The pixels' rays against the splat's plane: the part of the evaluation the forward and the
// backward share (each goes on to the depth and the alpha it needs). Inlined by force: as a call,
// its results would go through memory.
template <typename S>
struct PlaneHit {
  simd::MaskPair<S> pz_ok;   // p_z != 0
  simd::Pair<S> inv;         // 1 / p_z (1 where p_z = 0)
  simd::Pair<S> u, v, rho3;  // the intersection in the splat's tangent frame, u^2 + v^2
  simd::Pair<S> dx, dy;      // centre - pixel
  simd::MaskPair<S> use_2d;  // the low-pass filter wins
  simd::Pair<S> rho;         // the Gaussian's exponent: the low-pass's or the surfel's
  simd::Pair<S> z_hit;       // view z of the intersection
};

template <typename S>
__attribute__((always_inline)) inline PlaneHit<S> HitPlane(const Splat<S>& g, const SplatPlane<S>& plane,
                                                          const BlockLanes<S>& lanes, bool low_pass) {
  using PV = simd::Pair<S>;
  const PV& x = lanes.x;
  const PV& y = lanes.y;
  PlaneHit<S> h;
  const PV pxh = x * plane.a[0] + (y * plane.b[0] + plane.c[0]);
  const PV pyh = x * plane.a[1] + (y * plane.b[1] + plane.c[1]);
  const PV pzh = x * plane.a[2] + (y * plane.b[2] + plane.c[2]);
  h.pz_ok = pzh != S(0);
  h.inv = S(1) / simd::Select(h.pz_ok, pzh, simd::Splat2(S(1)));
  h.u = pxh * h.inv;
  h.v = pyh * h.inv;
  h.rho3 = h.u * h.u + h.v * h.v;
  h.dx = g.center[0] - x;
  h.dy = g.center[1] - y;
  const PV rho2 = S(kFilterInvSquare) * (h.dx * h.dx + h.dy * h.dy);
  h.use_2d = low_pass ? (rho2 < h.rho3) : simd::MaskPair<S>{};
  h.rho = simd::Select(h.use_2d, rho2, h.rho3);
  h.z_hit = h.u * g.tw[0] + h.v * g.tw[1] + g.tw[2];
  return h;
}

}  // namespace ATLASGS_RASTER_ISA
}  // namespace atlasgs::raster_kernels
