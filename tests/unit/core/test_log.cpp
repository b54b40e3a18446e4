#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "henav/core/log.hpp"

namespace {

struct Captured {
  henav::LogLevel level;
  std::string message;
};

TEST(Log, SinkReceivesMessagesAtOrAboveLevel) {
  std::vector<Captured> seen;
  henav::set_log_sink([&](henav::LogLevel l, std::string_view m) { seen.push_back({l, std::string(m)}); },
                      henav::LogLevel::Info);
  henav::log_debug("hidden");
  henav::log_info("shown");
  henav::log_error("also shown");
  henav::set_log_sink(nullptr);  // restore default
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].level, henav::LogLevel::Info);
  EXPECT_EQ(seen[0].message, "shown");
  EXPECT_EQ(seen[1].level, henav::LogLevel::Error);
  EXPECT_EQ(henav::log_level(), henav::LogLevel::Warning);
}

TEST(Log, OffSilencesEverything) {
  int calls = 0;
  henav::set_log_sink([&](henav::LogLevel, std::string_view) { ++calls; }, henav::LogLevel::Off);
  henav::log_error("dropped");
  henav::set_log_sink(nullptr);
  EXPECT_EQ(calls, 0);
}

TEST(Log, DefaultSinkWritesToStderr) {
  henav::set_log_sink(nullptr);
  testing::internal::CaptureStderr();
  henav::log_warning("careful");
  henav::log_info("not printed by default");
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "henav [warning] careful\n");
}

}  // namespace
