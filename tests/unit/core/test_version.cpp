#include <gtest/gtest.h>

#include <string>

#include "henav/version.hpp"

TEST(Version, MatchesProjectVersion) {
  EXPECT_EQ(std::string(henav::kVersionString),
            std::to_string(HENAV_VERSION_MAJOR) + "." + std::to_string(HENAV_VERSION_MINOR) + "." +
                std::to_string(HENAV_VERSION_PATCH));
  EXPECT_EQ(henav::kVersionMajor, 0);
  EXPECT_EQ(henav::kVersionMinor, 1);
}
