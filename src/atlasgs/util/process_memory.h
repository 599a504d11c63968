// The process's memory as Linux reports it (/proc/self/status), for logs and benchmarks.
#pragma once

#include <cstdint>

namespace atlasgs {

int64_t ResidentBytes();      // VmRSS now; 0 where /proc is not available
int64_t PeakResidentBytes();  // VmHWM, the peak so far; 0 where /proc is not available

}  // namespace atlasgs
