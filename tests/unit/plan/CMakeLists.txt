# One test binary for henav::plan, assembled from one list per area (frontend, backend,
# planner), each appending to HENAV_PLAN_TEST_SOURCES. Tests may use henav::sim worlds.
if(NOT TARGET henav_plan)
  return()
endif()
set(HENAV_PLAN_TEST_SOURCES "")
foreach(area frontend backend planner baselines)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake OPTIONAL)
endforeach()
henav_add_test_executable(henav_plan_tests SOURCES ${HENAV_PLAN_TEST_SOURCES} LIBS henav::plan henav::sim)
