# Back-end benchmarks: rebound + refinement time on seeded room scenes.
list(APPEND HENAV_PLAN_BENCH_SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_optimizer.cpp)
