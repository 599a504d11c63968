// Small string helpers for messages.
#pragma once

#include <string>
#include <vector>

namespace atlasgs {

// The first `count` names joined by ", ", followed by ", ..." when there are more: a message lists
// a few of many files without flooding the terminal.
inline std::string JoinFirst(const std::vector<std::string>& names, size_t count) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < count; ++i) s += (i ? ", " : "") + names[i];
  return names.size() > count ? s + ", ..." : s;
}

}  // namespace atlasgs
