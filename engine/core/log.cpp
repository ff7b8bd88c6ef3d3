#include "engine/core/log.h"

#include <atomic>
#include <cstdio>

namespace mrfs::core {
namespace {
std::atomic<LogLevel> g_level{LogLevel::info};
const char* label(LogLevel level) {
  switch (level) {
    case LogLevel::debug:
      return "debug";
    case LogLevel::info:
      return "info";
    case LogLevel::warning:
      return "warning";
    case LogLevel::error:
      return "error";
  }
  return "?";
}
}  // namespace

void set_log_level(LogLevel level) {
  g_level = level;
}

void log(LogLevel level, std::string_view message) {
  if (level < g_level.load()) return;
  std::fprintf(stderr, "[%s] %.*s\n", label(level), static_cast<int>(message.size()),
               message.data());
}

}  // namespace mrfs::core
