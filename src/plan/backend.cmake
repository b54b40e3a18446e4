# Back end of henav::plan: B-spline, cost terms, guide A*, NLopt optimiser and refinement.
list(APPEND HENAV_PLAN_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/bspline.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cost_term.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cost_smoothness.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cost_feasibility.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cost_collision.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cost_curvature.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cost_fitness.cpp)
list(APPEND HENAV_PLAN_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/guide_astar.cpp
  ${CMAKE_CURRENT_LIST_DIR}/optimizer.cpp)
