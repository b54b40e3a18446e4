#pragma once
// The one place tests read HENAV_TEST_SEED (conventions §10): a seed given there overrides each
// suite's own default, so a failure printed with its seed can be rerun exactly.
#include <cstdint>
#include <cstdlib>

namespace henav_test {

inline std::uint64_t seed_from_env(std::uint64_t fallback) {
  const char* s = std::getenv("HENAV_TEST_SEED");
  return s != nullptr ? static_cast<std::uint64_t>(std::strtoull(s, nullptr, 10)) : fallback;
}

}  // namespace henav_test
