# AG-Planner tests: trajectory (modes, yaw, energy, collision), planner pipeline, replan FSM.
list(APPEND HENAV_PLAN_TEST_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/test_trajectory.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_ag_planner.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_replanner.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_snapshot.cpp)
