# One benchmark binary for henav::ssc, assembled from one list per area, each appending to
# HENAV_SSC_BENCH_SOURCES.
if(NOT TARGET henav_ssc)
  return()
endif()
set(HENAV_SSC_BENCH_SOURCES "")
foreach(area weights tensor sparse attention graph)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake OPTIONAL)
endforeach()
if(HENAV_SSC_BENCH_SOURCES)
  henav_add_benchmark(henav_ssc_bench SOURCES ${HENAV_SSC_BENCH_SOURCES} LIBS henav::ssc)
endif()
