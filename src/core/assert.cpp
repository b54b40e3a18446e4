#include "henav/core/assert.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>

namespace henav {
namespace {

void default_handler(const char* expr, const char* file, int line) {
  std::fprintf(stderr, "henav: internal invariant failed: %s at %s:%d\n", expr, file, line);
  std::abort();
}

std::atomic<AssertHandler> g_handler{default_handler};

}  // namespace

AssertHandler set_assert_handler(AssertHandler handler) noexcept {
  return g_handler.exchange(handler ? handler : default_handler);
}

namespace detail {
void assert_failed(const char* expr, const char* file, int line) {
  g_handler.load()(expr, file, line);
  // A handler that returns would let execution continue past a broken invariant.
  std::abort();
}
}  // namespace detail

}  // namespace henav
