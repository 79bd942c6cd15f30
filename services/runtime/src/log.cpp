// Log lines on stderr with a UTC timestamp, the process name and pid.
#include "ardop/runtime/log.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "ardop/runtime/clock.hpp"

namespace ardop::runtime {
namespace {

std::string g_name = "ardop";

LogLevel initial_level() {
  const char* env = std::getenv("ARDOP_LOG_LEVEL");
  if (env != nullptr && std::strcmp(env, "debug") == 0) return LogLevel::kDebug;
  return LogLevel::kInfo;
}
LogLevel g_level = initial_level();

const char* level_name(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "DEBUG";
    case LogLevel::kInfo:
      return "INFO";
    case LogLevel::kWarn:
      return "WARN";
    case LogLevel::kError:
      return "ERROR";
  }
  return "?";
}

}  // namespace

void set_log_name(const std::string& process_name) {
  g_name = process_name;
}
void set_log_level(LogLevel level) {
  g_level = level;
}

int64_t now_utime() {
  return runtime_clock().now_utime();
}

void vlog(LogLevel level, const char* format, va_list args) {
  if (level < g_level) return;
  const int64_t utime = wall_utime();  // log stamps stay wall time under --sim-time
  const std::time_t seconds = static_cast<std::time_t>(utime / 1000000);
  std::tm tm{};
  gmtime_r(&seconds, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &tm);
  char message[1024];
  std::vsnprintf(message, sizeof message, format, args);
  // One fprintf per line so lines from several threads do not interleave.
  std::fprintf(stderr, "%s.%03dZ %s[%d] %s: %s\n", stamp, static_cast<int>(utime / 1000 % 1000),
               g_name.c_str(), static_cast<int>(getpid()), level_name(level), message);
}

void log(LogLevel level, const char* format, ...) {
  va_list args;
  va_start(args, format);
  vlog(level, format, args);
  va_end(args);
}

}  // namespace ardop::runtime
