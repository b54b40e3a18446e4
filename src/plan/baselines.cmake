# Baselines (issue 5 §3): ego (EGO-Planner behaviour), esdf (TABV / AGRNav-like, ESDF + NLopt),
# astar (HDF-style grid A*), as LocalPlanner implementations; include/henav/plan/baselines.hpp.
list(APPEND HENAV_PLAN_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/baseline_common.cpp
  ${CMAKE_CURRENT_LIST_DIR}/baseline_ego.cpp
  ${CMAKE_CURRENT_LIST_DIR}/baseline_esdf.cpp
  ${CMAKE_CURRENT_LIST_DIR}/baseline_astar.cpp)
