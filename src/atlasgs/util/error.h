// Errors: library code throws atlasgs::Error with a message that names the file and what is wrong;
// the CLI catches it once, prints one line and exits non-zero.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace atlasgs {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

template <typename... Args>
std::string StrCat(Args&&... args) {
  std::ostringstream out;
  (out << ... << std::forward<Args>(args));
  return out.str();
}

}  // namespace atlasgs

// Throws atlasgs::Error(StrCat(...)) when cond is false. For bad input and violated preconditions.
#define ATLASGS_CHECK(cond, ...)                                   \
  do {                                                             \
    if (!(cond)) throw ::atlasgs::Error(::atlasgs::StrCat(__VA_ARGS__)); \
  } while (0)
