#pragma once
// Symbol visibility: henav libraries are built with hidden visibility; public API is
// marked HENAV_API. Static builds need nothing.
#if defined(HENAV_SHARED_BUILD) && (defined(__GNUC__) || defined(__clang__))
#define HENAV_API __attribute__((visibility("default")))
#else
#define HENAV_API
#endif
