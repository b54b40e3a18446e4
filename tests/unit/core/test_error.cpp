#include <gtest/gtest.h>

#include "henav/core/assert.hpp"
#include "henav/core/error.hpp"
#include "henav/core/status.hpp"

namespace {

TEST(Error, CarriesCodeMessageAndContext) {
  const henav::Error e(henav::ErrorCode::ParseError, "bad magic", "weights.hnw @ byte 0");
  EXPECT_EQ(e.code(), henav::ErrorCode::ParseError);
  EXPECT_EQ(e.message(), "bad magic");
  EXPECT_EQ(e.context(), "weights.hnw @ byte 0");
  EXPECT_STREQ(e.what(), "ParseError: bad magic (weights.hnw @ byte 0)");
}

TEST(Error, IsARuntimeError) {
  try {
    throw henav::Error(henav::ErrorCode::InvalidArgument, "resolution must be > 0");
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "InvalidArgument: resolution must be > 0");
    return;
  }
  FAIL() << "not caught as std::runtime_error";
}

TEST(Error, EveryCodeHasAName) {
  for (int c = 0; c <= static_cast<int>(henav::ErrorCode::UnexpectedTensor); ++c) {
    EXPECT_NE(henav::to_string(static_cast<henav::ErrorCode>(c)), "Unknown") << c;
  }
}

TEST(Status, OkAndFailure) {
  EXPECT_TRUE(henav::Status().is_ok());
  EXPECT_TRUE(static_cast<bool>(henav::Status::ok()));
  const auto s = henav::Status::failure("resolution: must be > 0, got -1");
  EXPECT_FALSE(s.is_ok());
  EXPECT_EQ(s.message(), "resolution: must be > 0, got -1");
}

struct AssertThrown {};
void throwing_handler(const char*, const char*, int) { throw AssertThrown{}; }

TEST(Assert, HandlerIsReplaceable) {
  auto previous = henav::set_assert_handler(throwing_handler);
  EXPECT_THROW(HENAV_ASSERT(1 + 1 == 3), AssertThrown);
  EXPECT_NO_THROW(HENAV_ASSERT(1 + 1 == 2));
  henav::set_assert_handler(previous);
}

TEST(AssertDeathTest, DefaultHandlerAborts) {
  EXPECT_DEATH(HENAV_ASSERT(false), "internal invariant failed");
}

}  // namespace
