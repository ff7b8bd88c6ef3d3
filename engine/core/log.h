// Minimal leveled logging to stderr; progress lines for long work go through log_info.
#pragma once

#include <functional>
#include <string_view>

namespace mrfs::core {

enum class LogLevel { debug, info, warning, error };

void set_log_level(LogLevel level);
const char* log_level_name(LogLevel level);
// Also hands every logged line to `listener` (the editor's log pane); empty: stderr only.
// Called on whichever thread logs.
void set_log_listener(std::function<void(LogLevel, std::string_view)> listener);
void log(LogLevel level, std::string_view message);
inline void log_info(std::string_view m) {
  log(LogLevel::info, m);
}
inline void log_warning(std::string_view m) {
  log(LogLevel::warning, m);
}
inline void log_error(std::string_view m) {
  log(LogLevel::error, m);
}

}  // namespace mrfs::core
