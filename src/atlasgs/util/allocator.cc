#include "atlasgs/util/allocator.h"

#include <algorithm>

#include "atlasgs/util/process_memory.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace atlasgs {

void ConfigureHeapForLargeTensors() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_MAX, 0);                // no mmap()ed chunks: large blocks come from (and return to) the heap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);    // return free heap memory to the OS only above 1 GiB
  mallopt(M_TOP_PAD, 64 << 20);          // grow the heap in 64 MiB steps
#endif
}

int64_t ReleaseFreeHeapMemory() {
#if defined(__GLIBC__)
  const int64_t before = ResidentBytes();
  malloc_trim(0);
  return std::max<int64_t>(0, before - ResidentBytes());
#else
  return 0;
#endif
}

}  // namespace atlasgs
