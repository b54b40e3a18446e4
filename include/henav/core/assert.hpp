#pragma once
// HENAV_ASSERT checks internal invariants (never user input). On failure it calls a
// replaceable handler, which aborts by default so a host can log and stop safely.
#include "henav/export.hpp"

namespace henav {

using AssertHandler = void (*)(const char* expr, const char* file, int line);

// Returns the previous handler. Passing nullptr restores the default (print + abort).
HENAV_API AssertHandler set_assert_handler(AssertHandler handler) noexcept;

namespace detail {
HENAV_API void assert_failed(const char* expr, const char* file, int line);
}  // namespace detail

}  // namespace henav

#define HENAV_ASSERT(expr) \
  ((expr) ? static_cast<void>(0) : ::henav::detail::assert_failed(#expr, __FILE__, __LINE__))

#ifndef NDEBUG
#define HENAV_DEBUG_ASSERT(expr) HENAV_ASSERT(expr)
#else
#define HENAV_DEBUG_ASSERT(expr) static_cast<void>(0)
#endif
