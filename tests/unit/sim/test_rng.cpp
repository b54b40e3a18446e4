#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "henav/sim/rng.hpp"

using henav::sim::derive_seed;
using henav::sim::Rng;
using henav::sim::splitmix64;

TEST(Rng, SplitMix64GoldenValues) {
  std::uint64_t s = 0;
  EXPECT_EQ(splitmix64(s), 0xE220A8397B1DCDAFull);  // the published first output for state 0
  EXPECT_EQ(splitmix64(s), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(splitmix64(s), 0x06C45D188009454Full);
}

TEST(Rng, XoshiroGoldenValues) {
  // Pinned: a change here changes every generated world.
  Rng rng(42);
  const std::uint64_t expected[4] = {0x15780B2E0C2EC716ull, 0x6104D9866D113A7Eull, 0xAE17533239E499A1ull, 0xECB8AD4703B360A1ull};
  for (std::uint64_t e : expected) EXPECT_EQ(rng.next_u64(), e);
  Rng r2(42);
  r2.next_u64();
  EXPECT_EQ(r2.uniform(), static_cast<double>(0x6104D9866D113A7Eull >> 11) * 0x1.0p-53);
  Rng r3(7);
  const std::int64_t ints[5] = {3, 3, 8, -1, 3};
  for (std::int64_t e : ints) EXPECT_EQ(r3.uniform_int(-3, 9), e);
}

TEST(Rng, SameSeedSameSequenceDifferentSeedDiffers) {
  Rng a(123), b(123), c(124);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    differs |= x != c.next_u64();
  }
  EXPECT_TRUE(differs);
  a.reseed(5);
  b.reseed(5);
  EXPECT_EQ(a.uniform(), b.uniform());
}

TEST(Rng, UniformStaysInRange) {
  Rng rng(1);
  double sum = 0.0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    const double v = rng.uniform(-2.0, 3.0);
    ASSERT_GE(v, -2.0);
    ASSERT_LT(v, 3.0);
    sum += u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.01);
}

TEST(Rng, UniformIntIsInclusiveAndRoughlyFlat) {
  Rng rng(2);
  std::vector<int> counts(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const auto v = rng.uniform_int(10, 16);
    ASSERT_GE(v, 10);
    ASSERT_LE(v, 16);
    ++counts[static_cast<std::size_t>(v - 10)];
  }
  for (int c : counts) EXPECT_NEAR(c, n / 7, 500);
  EXPECT_EQ(rng.uniform_int(4, 4), 4);
}

TEST(Rng, NormalHasUnitMoments) {
  Rng rng(3);
  double s = 0.0, s2 = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.02);
}

TEST(Rng, DerivedSeedsAreDistinct) {
  EXPECT_NE(derive_seed(1, 0), derive_seed(1, 1));
  EXPECT_NE(derive_seed(1, 1), derive_seed(2, 1));
  EXPECT_EQ(derive_seed(9, 3), derive_seed(9, 3));
}
