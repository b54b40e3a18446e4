#pragma once
// Deterministic random numbers for worlds, sensor noise and trials. The standard library's
// distributions are implementation-defined, so henav uses its own: SplitMix64 expands the seed
// into xoshiro256** state, and the conversions to double / integer below are exact integer or
// IEEE arithmetic, so the same seed gives the same sequence on every machine and library.
// (normal() uses std::log and std::sqrt; it is reproducible on one platform, and in practice
// across glibc versions, but is not part of the cross-platform guarantee.)
#include <cstdint>

#include "henav/export.hpp"

namespace henav::sim {

// One SplitMix64 step: advances `state` and returns the next output.
HENAV_API std::uint64_t splitmix64(std::uint64_t& state) noexcept;

// A seed derived from `seed` and a stream index (e.g. a redraw count or frame number).
HENAV_API std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) noexcept;

class HENAV_API Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) noexcept { reseed(seed); }
  void reseed(std::uint64_t seed) noexcept;

  std::uint64_t next_u64() noexcept;             // xoshiro256**
  double uniform() noexcept;                     // [0, 1), 53 random bits
  double uniform(double lo, double hi) noexcept; // [lo, hi)
  // Uniform integer in [lo, hi] (inclusive), unbiased (rejection). Requires lo <= hi.
  std::int64_t uniform_int(std::int64_t lo, std::int64_t hi) noexcept;
  bool bernoulli(double p) noexcept { return uniform() < p; }
  double normal() noexcept;  // standard normal (Marsaglia polar method)

 private:
  std::uint64_t s_[4] = {0, 0, 0, 0};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace henav::sim
