#include "atlasgs/viewer/splat_records.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

namespace atlasgs {
namespace {

uint8_t ToByte(double v) { return uint8_t(std::clamp(std::lround(v * 255.0), 0L, 255L)); }
uint8_t QuatByte(double v) { return uint8_t(std::clamp(std::lround(v * 128.0 + 128.0), 0L, 255L)); }

}  // namespace

SplatRecords EncodeSplatRecords(const SplatCloud& splats, size_t max_splats) {
  SplatRecords out;
  std::vector<size_t> order;
  std::vector<double> importance(splats.size(), 0.0);
  for (size_t i = 0; i < splats.size(); ++i) {
    const double opacity = 1.0 / (1.0 + std::exp(-double(splats.opacity_logit[i])));
    if (!(opacity * 255.0 >= 0.5) || !splats.positions[i].allFinite()) {  // rounds to alpha 0 (or NaN)
      ++out.invisible;
      continue;
    }
    importance[i] = opacity * std::exp(double(splats.log_scales[i][0]) + double(splats.log_scales[i][1]));
    order.push_back(i);
  }
  if (max_splats > 0 && order.size() > max_splats) {
    out.over_budget = order.size() - max_splats;
    std::nth_element(order.begin(), order.begin() + max_splats, order.end(),
                     [&](size_t a, size_t b) { return importance[a] > importance[b]; });
    order.resize(max_splats);
    std::sort(order.begin(), order.end());  // the cloud's own order, for reproducible files
  }
  out.count = order.size();
  out.bytes.resize(out.count * kSplatRecordBytes);
  uint8_t* p = out.bytes.data();
  for (size_t i : order) {
    float f[6];
    for (int k = 0; k < 3; ++k) {
      f[k] = splats.positions[i][k];
      f[3 + k] = std::exp(splats.log_scales[i][k]);
    }
    std::memcpy(p, f, sizeof(f));
    const Eigen::Vector3f& dc = splats.sh_dc[i];
    p[24] = ToByte(0.5 + kShC0 * dc[0]);
    p[25] = ToByte(0.5 + kShC0 * dc[1]);
    p[26] = ToByte(0.5 + kShC0 * dc[2]);
    p[27] = ToByte(1.0 / (1.0 + std::exp(-double(splats.opacity_logit[i]))));
    const Eigen::Vector4f q = splats.rotations[i].normalized();  // (w, x, y, z)
    for (int k = 0; k < 4; ++k) p[28 + k] = QuatByte(q[k]);
    p += kSplatRecordBytes;
  }
  return out;
}

}  // namespace atlasgs
