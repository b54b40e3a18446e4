# Planner front end benchmarks (hybrid A* on seeded room and corridor scenes).
list(APPEND HENAV_PLAN_BENCH_SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_hybrid_astar.cpp)
