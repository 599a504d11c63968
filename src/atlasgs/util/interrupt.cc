#include "atlasgs/util/interrupt.h"

namespace atlasgs {

namespace {
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");
std::atomic<bool> g_interrupt{false};  // constant-initialised: no guard for the handler to race
}  // namespace

std::atomic<bool>& InterruptFlag() { return g_interrupt; }

void ThrowIfInterrupted(const std::string& during) {
  if (InterruptRequested()) throw Interrupted("interrupted during " + during);
}

}  // namespace atlasgs
