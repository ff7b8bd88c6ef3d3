#include "engine/core/log.h"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace mrfs::core {
namespace {
std::atomic<LogLevel> g_level{LogLevel::info};
std::mutex g_listener_mutex;
std::function<void(LogLevel, std::string_view)> g_listener;
}  // namespace

const char* log_level_name(LogLevel level) {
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

void set_log_level(LogLevel level) {
  g_level = level;
}

void log(LogLevel level, std::string_view message) {
  if (level < g_level.load()) return;
  std::fprintf(stderr, "[%s] %.*s\n", log_level_name(level), static_cast<int>(message.size()),
               message.data());
  std::lock_guard lock(g_listener_mutex);
  if (g_listener) g_listener(level, message);
}

void set_log_listener(std::function<void(LogLevel, std::string_view)> listener) {
  std::lock_guard lock(g_listener_mutex);
  g_listener = std::move(listener);
}

}  // namespace mrfs::core
