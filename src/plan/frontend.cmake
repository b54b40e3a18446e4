# Planner front end: problem, status, energy model, kinodynamic hybrid A*.
list(APPEND HENAV_PLAN_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/status.cpp
  ${CMAKE_CURRENT_LIST_DIR}/problem.cpp
  ${CMAKE_CURRENT_LIST_DIR}/energy.cpp
  ${CMAKE_CURRENT_LIST_DIR}/body_clearance.cpp
  ${CMAKE_CURRENT_LIST_DIR}/ground_field.cpp
  ${CMAKE_CURRENT_LIST_DIR}/hybrid_astar.cpp
  ${CMAKE_CURRENT_LIST_DIR}/hybrid_astar_math.cpp)
