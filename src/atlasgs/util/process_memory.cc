#include "atlasgs/util/process_memory.h"

#include <fstream>
#include <string>

namespace atlasgs {
namespace {

int64_t StatusKilobytes(const char* key) {
  std::ifstream in("/proc/self/status");
  const std::string prefix = std::string(key) + ":";
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(prefix, 0) == 0) return std::stoll(line.substr(prefix.size())) * 1024;
  return 0;
}

}  // namespace

int64_t ResidentBytes() { return StatusKilobytes("VmRSS"); }
int64_t PeakResidentBytes() { return StatusKilobytes("VmHWM"); }

}  // namespace atlasgs
