# Planner front end tests: problem, termination, energy model, hybrid A*.
list(APPEND HENAV_PLAN_TEST_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/test_problem.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_energy.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_hybrid_astar.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_body_clearance.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_ground_field.cpp)
