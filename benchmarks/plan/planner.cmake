# AG-Planner benchmarks: per-plan time (front end, optimisation, refinement, total) of new 7 m
# trajectories from rest on seeded room and corridor scenes.
list(APPEND HENAV_PLAN_BENCH_SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_plan.cpp)
