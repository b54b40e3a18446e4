# AG-Planner: front end + back end + modes (ag_planner), the executed trajectory, the replan FSM.
list(APPEND HENAV_PLAN_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/trajectory.cpp
  ${CMAKE_CURRENT_LIST_DIR}/local_planner.cpp
  ${CMAKE_CURRENT_LIST_DIR}/path_fit.cpp
  ${CMAKE_CURRENT_LIST_DIR}/ag_planner.cpp
  ${CMAKE_CURRENT_LIST_DIR}/replanner.cpp
  ${CMAKE_CURRENT_LIST_DIR}/snapshot.cpp)
