// Minimal levelled logging to stderr, serialised across threads.
#pragma once

#include <string>

#include "atlasgs/util/error.h"

namespace atlasgs {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };

void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
void LogMessage(LogLevel level, const std::string& message);

template <typename... Args>
void LogInfo(Args&&... args) { LogMessage(LogLevel::kInfo, StrCat(std::forward<Args>(args)...)); }
template <typename... Args>
void LogWarning(Args&&... args) { LogMessage(LogLevel::kWarning, StrCat(std::forward<Args>(args)...)); }
template <typename... Args>
void LogDebug(Args&&... args) { LogMessage(LogLevel::kDebug, StrCat(std::forward<Args>(args)...)); }

}  // namespace atlasgs
