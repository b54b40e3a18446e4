#pragma once
// The inference context: what every henav::ssc kernel is told about how to run. The library
// never starts threads by itself or reads the environment; the caller sets the thread count
// here (ncnn Option::num_threads, XNNPACK's thread-pool argument).
#include <cstdint>
#include <string_view>

#include "henav/export.hpp"

namespace henav::ssc {

enum class Isa : std::uint8_t { Scalar = 0, Avx2 = 1, Avx512 = 2 };

HENAV_API std::string_view to_string(Isa isa) noexcept;

// The best instruction set this CPU supports among those henav has kernels for.
HENAV_API Isa detect_isa() noexcept;

struct Context {
  int threads = 1;            // >= 1; kernels parallelise over rows, offsets or tiles, never inner channels
  bool force_reference = false;  // run the plain reference kernels (the oracle) instead of optimised ones
  Isa max_isa = Isa::Avx512;  // cap the dispatcher (e.g. to compare variants); the CPU's own limit applies too

  // What the dispatcher will actually use: min(max_isa, detect_isa()), Scalar if force_reference.
  Isa isa() const noexcept {
    if (force_reference) return Isa::Scalar;
    const Isa cpu = detect_isa();
    return static_cast<std::uint8_t>(cpu) < static_cast<std::uint8_t>(max_isa) ? cpu : max_isa;
  }
};

}  // namespace henav::ssc
