#include "atlasgs/util/log.h"

#include <atomic>
#include <iostream>
#include <mutex>

namespace atlasgs {
namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::kInfo)};
std::mutex g_mutex;
}  // namespace

void SetLogLevel(LogLevel level) { g_level = static_cast<int>(level); }
LogLevel GetLogLevel() { return static_cast<LogLevel>(g_level.load()); }

void LogMessage(LogLevel level, const std::string& message) {
  if (static_cast<int>(level) < g_level) return;
  static const char* kNames[] = {"debug", "info", "warning", "error"};
  std::lock_guard<std::mutex> lock(g_mutex);
  std::cerr << "[" << kNames[static_cast<int>(level)] << "] " << message << std::endl;
}

}  // namespace atlasgs
