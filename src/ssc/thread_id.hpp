#pragma once
// The calling thread's index inside an OpenMP parallel region (0 outside one or without OpenMP):
// selects a per-thread slice of a scratch buffer.
#if defined(HENAV_HAVE_OPENMP)
#include <omp.h>
#endif

namespace henav::ssc::detail {

inline int thread_id() noexcept {
#if defined(HENAV_HAVE_OPENMP)
  return omp_get_thread_num();
#else
  return 0;
#endif
}

}  // namespace henav::ssc::detail
