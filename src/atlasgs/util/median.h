// The median of a sample (the upper one for an even count, as nth_element gives it), 0 when empty.
#pragma once

#include <algorithm>
#include <vector>

namespace atlasgs {

inline double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

}  // namespace atlasgs
