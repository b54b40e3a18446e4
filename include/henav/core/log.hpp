#pragma once
// A replaceable log sink. The host owns logging: by default messages at Warning and above
// go to stderr; set_log_sink() redirects or silences them. henav never writes to stdout.
#include <functional>
#include <string>
#include <string_view>

#include "henav/export.hpp"

namespace henav {

enum class LogLevel { Debug = 0, Info = 1, Warning = 2, Error = 3, Off = 4 };

HENAV_API std::string_view to_string(LogLevel level) noexcept;

using LogSink = std::function<void(LogLevel, std::string_view message)>;

// Replace the sink; messages below `min_level` are dropped before the sink is called.
// Passing an empty sink restores the default stderr sink. Thread-safe.
HENAV_API void set_log_sink(LogSink sink, LogLevel min_level = LogLevel::Warning);
HENAV_API void set_log_level(LogLevel min_level);
HENAV_API LogLevel log_level() noexcept;
HENAV_API void log(LogLevel level, std::string_view message);

inline void log_debug(std::string_view m) { log(LogLevel::Debug, m); }
inline void log_info(std::string_view m) { log(LogLevel::Info, m); }
inline void log_warning(std::string_view m) { log(LogLevel::Warning, m); }
inline void log_error(std::string_view m) { log(LogLevel::Error, m); }

}  // namespace henav
