# Back-end tests: B-spline, cost terms, guide A*, optimiser.
list(APPEND HENAV_PLAN_TEST_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/test_bspline.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_costs.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_guide_astar.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_optimizer.cpp)
