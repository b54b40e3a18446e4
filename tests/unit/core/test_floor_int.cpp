#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "henav/core/floor_int.hpp"

namespace {

// The saturating floor the cell lookups rely on: std::floor within +-1e9, clamped outside it.
int reference(double x) {
  if (std::isnan(x) || x <= -1e9) return -1000000000;
  if (x >= 1e9) return 1000000000;
  return static_cast<int>(std::floor(x));
}

TEST(FloorToInt, MatchesTheSaturatingFloor) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double x : {0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999999, -2.999999, -3.0, 1e-300, -1e-300, 123456.75,
                   -123456.75, 999999999.5, -999999999.5, 1e9, -1e9, 1e9 + 1, -1e9 - 1, 1e300, -1e300, inf,
                   -inf, nan, std::nextafter(-1e9, 0.0), std::nextafter(1e9, 0.0)})
    EXPECT_EQ(henav::floor_to_int(x), reference(x)) << "x = " << x;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> cells(-2000.0, 2000.0);
  std::uniform_int_distribution<int> whole(-2000, 2000);
  for (int k = 0; k < 100000; ++k) {
    const double x = k % 4 == 0 ? static_cast<double>(whole(rng)) : cells(rng);
    const double y = k % 8 == 1 ? std::nextafter(x, -inf) : x;
    ASSERT_EQ(henav::floor_to_int(y), reference(y)) << "x = " << y;
  }
}

}  // namespace
