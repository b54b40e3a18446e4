# Baseline planners (ego, esdf, astar) in the same checks as AG-Planner, and the ESDF
# optimiser's cost terms.
list(APPEND HENAV_PLAN_TEST_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/test_baseline_planners.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_baseline_costs.cpp)
