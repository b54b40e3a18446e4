#include "henav/core/log.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace henav {

std::string_view to_string(LogLevel level) noexcept {
  switch (level) {
    case LogLevel::Debug: return "debug";
    case LogLevel::Info: return "info";
    case LogLevel::Warning: return "warning";
    case LogLevel::Error: return "error";
    case LogLevel::Off: return "off";
  }
  return "unknown";
}

namespace {

void stderr_sink(LogLevel level, std::string_view message) {
  std::fprintf(stderr, "henav [%.*s] %.*s\n", static_cast<int>(to_string(level).size()),
               to_string(level).data(), static_cast<int>(message.size()), message.data());
}

struct LogState {
  std::mutex mutex;
  LogSink sink = stderr_sink;
  std::atomic<int> min_level{static_cast<int>(LogLevel::Warning)};
};

LogState& state() {
  static LogState s;
  return s;
}

}  // namespace

void set_log_sink(LogSink sink, LogLevel min_level) {
  LogState& s = state();
  std::lock_guard<std::mutex> lock(s.mutex);
  s.sink = sink ? std::move(sink) : LogSink(stderr_sink);
  s.min_level.store(static_cast<int>(min_level));
}

void set_log_level(LogLevel min_level) { state().min_level.store(static_cast<int>(min_level)); }

LogLevel log_level() noexcept { return static_cast<LogLevel>(state().min_level.load()); }

void log(LogLevel level, std::string_view message) {
  LogState& s = state();
  if (level == LogLevel::Off || static_cast<int>(level) < s.min_level.load()) return;
  std::lock_guard<std::mutex> lock(s.mutex);
  s.sink(level, message);
}

}  // namespace henav
