// Log lines on stderr, one event per line, in a form that reads well in a
// terminal and greps well in a file:
//   2026-12-13T15:30:00.123Z ardop-motion[1234] WARN: message
#pragma once

#include <cstdarg>
#include <string>

namespace ardop::runtime {

enum class LogLevel { kDebug, kInfo, kWarn, kError };

// Sets the process name shown on every line (done once by the runtime).
void set_log_name(const std::string& process_name);
// Lines below this level are not printed (default kInfo; ARDOP_LOG_LEVEL=debug lowers it).
void set_log_level(LogLevel level);

void log(LogLevel level, const char* format, ...) __attribute__((format(printf, 2, 3)));
void vlog(LogLevel level, const char* format, va_list args);

#define ARDOP_LOG_DEBUG(...) ::ardop::runtime::log(::ardop::runtime::LogLevel::kDebug, __VA_ARGS__)
#define ARDOP_LOG_INFO(...) ::ardop::runtime::log(::ardop::runtime::LogLevel::kInfo, __VA_ARGS__)
#define ARDOP_LOG_WARN(...) ::ardop::runtime::log(::ardop::runtime::LogLevel::kWarn, __VA_ARGS__)
#define ARDOP_LOG_ERROR(...) ::ardop::runtime::log(::ardop::runtime::LogLevel::kError, __VA_ARGS__)

// The runtime clock's time in microseconds since the epoch (clock.hpp): wall
// time, or simulated time under --sim-time. The `utime` of every message.
int64_t now_utime();

}  // namespace ardop::runtime
