// Splats as the page's splat renderer reads them: the 32-byte ".splat" records of antimatter15's
// WebGL viewer (which Spark, gsplat.js and most web viewers read), little-endian:
//   float32 x, y, z          centre
//   float32 sx, sy, sz       scales (linear, not log)
//   uint8   r, g, b, a       colour (the SH DC term as display RGB) and opacity, x 255
//   uint8   qw, qx, qy, qz   unit rotation, x 128 + 128
// A page has a size budget: past it the splats that contribute most (opacity x area) are kept.
#pragma once

#include <cstdint>
#include <vector>

#include "atlasgs/report/splat_ply.h"

namespace atlasgs {

inline constexpr size_t kSplatRecordBytes = 32;

struct SplatRecords {
  std::vector<uint8_t> bytes;  // count x kSplatRecordBytes
  size_t count = 0;            // records written
  size_t invisible = 0;        // splats left out for an opacity under 1/255
  size_t over_budget = 0;      // visible splats left out by max_splats
};

// max_splats = 0: no budget.
SplatRecords EncodeSplatRecords(const SplatCloud& splats, size_t max_splats);

}  // namespace atlasgs
