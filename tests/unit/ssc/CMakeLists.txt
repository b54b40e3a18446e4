# One test binary for henav::ssc, assembled from one list per area (weights, tensor, sparse),
# each appending to HENAV_SSC_TEST_SOURCES.
if(NOT TARGET henav_ssc)
  return()
endif()
set(HENAV_SSC_TEST_SOURCES test_context.cpp)
foreach(area weights tensor sparse attention io graph)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake OPTIONAL)
endforeach()
henav_add_test_executable(henav_ssc_tests SOURCES ${HENAV_SSC_TEST_SOURCES} LIBS henav::ssc)
