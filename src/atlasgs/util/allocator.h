// Process-wide heap settings for training: libtorch allocates and frees tensors of tens of MB
// every iteration (per-surfel parameters, gradients, Adam moments). glibc serves allocations above
// its mmap threshold (at most 32 MiB) with fresh mmap()s, so every such tensor costs a round of
// page faults and page clearing; with 240k explicit surfels this tripled the time per iteration.
// Keeping everything on the heap, and not trimming it, lets freed blocks be reused.
#pragma once

#include <cstdint>

namespace atlasgs {

// Call once at start-up, before any large allocation. No effect on non-glibc platforms.
void ConfigureHeapForLargeTensors();

// Returns the heap's free memory to the OS, including the free pages between blocks in use (glibc
// malloc_trim), which the settings above otherwise keep: for the end of a set-up that freed much
// between long-lived blocks (loading a scene frees its COLMAP model and each frame's float32 maps
// between the frames' compact maps). Returns the resident bytes it released (0 where unsupported).
int64_t ReleaseFreeHeapMemory();

}  // namespace atlasgs
