#include <gtest/gtest.h>

#include <string>

#include "henav/core/crc32.hpp"

TEST(Crc32, KnownVectors) {
  EXPECT_EQ(henav::crc32("", 0), 0x00000000u);
  const std::string check = "123456789";  // the standard check value of CRC-32/ISO-HDLC
  EXPECT_EQ(henav::crc32(check.data(), check.size()), 0xCBF43926u);
  const std::string fox = "The quick brown fox jumps over the lazy dog";
  EXPECT_EQ(henav::crc32(fox.data(), fox.size()), 0x414FA339u);
}

TEST(Crc32, IsIncremental) {
  const std::string s = "The quick brown fox jumps over the lazy dog";
  const std::uint32_t whole = henav::crc32(s.data(), s.size());
  for (std::size_t cut = 0; cut <= s.size(); ++cut) {
    const std::uint32_t part = henav::crc32(s.data() + cut, s.size() - cut, henav::crc32(s.data(), cut));
    EXPECT_EQ(part, whole) << "cut at " << cut;
  }
}
