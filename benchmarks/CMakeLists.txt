if(CMAKE_BUILD_TYPE STREQUAL "Debug")
  message(WARNING "henav: benchmarks in a Debug build measure nothing useful")
endif()

# henav_add_benchmark(<name> SOURCES ... LIBS ...)
function(henav_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark benchmark::benchmark_main)
  # Benchmarks share shape tables and scene builders with the tests.
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  henav_setup_target(${name})
  if(HENAV_BUILD_TESTS)
    # Smoke only: catches crashes, measures nothing.
    add_test(NAME bench.smoke.${name}
             COMMAND ${name} --benchmark_min_time=0.01)
    set_tests_properties(bench.smoke.${name} PROPERTIES LABELS slow)
  endif()
endfunction()

add_subdirectory(ssc)
add_subdirectory(map)
add_subdirectory(plan)
add_subdirectory(sim)
