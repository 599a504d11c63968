// A process-wide interrupt request: the CLI's Ctrl-C (SIGINT) and SIGTERM handlers set it. Training
// stops at the next iteration with a checkpoint (RunTraining's stop flag is this one); the long set-up
// work before the first iteration (loading the frames, the depth anchoring) polls it and throws
// Interrupted, which the CLI reports as "interrupted" with exit status 130. Parallel loops must not
// throw: they skip their remaining items while InterruptRequested() and throw after the loop.
#pragma once

#include <atomic>
#include <string>

#include "atlasgs/util/error.h"

namespace atlasgs {

class Interrupted : public Error {
 public:
  using Error::Error;
};

// The flag (async-signal-safe to set: lock-free atomic).
std::atomic<bool>& InterruptFlag();
inline bool InterruptRequested() { return InterruptFlag().load(std::memory_order_relaxed); }
// Throws Interrupted("interrupted during <during>") if an interrupt was requested.
void ThrowIfInterrupted(const std::string& during);

}  // namespace atlasgs
