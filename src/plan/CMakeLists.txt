# henav::plan is assembled from one list file per area, each appending to HENAV_PLAN_SOURCES:
#   frontend.cmake  problem, status, energy model, kinodynamic hybrid A*
#   backend.cmake   B-spline, cost terms, guide A*, NLopt optimiser, refinement
#   planner.cmake   AG-Planner (front end + back end + modes) and the replanner
set(HENAV_PLAN_SOURCES "")
foreach(area frontend backend planner baselines)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake OPTIONAL)
endforeach()
if(HENAV_PLAN_SOURCES)
  henav_add_library(plan SOURCES ${HENAV_PLAN_SOURCES} PUBLIC_DEPS henav::core henav::map
                    PRIVATE_DEPS NLopt::nlopt)
endif()
