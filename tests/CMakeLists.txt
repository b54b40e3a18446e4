include(GoogleTest)

# henav_add_test_executable(<name> SOURCES ... LIBS ...): one gtest binary per module,
# discovered at test time, labelled `unit`.
function(henav_add_test_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  henav_setup_target(${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS unit
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endfunction()

add_subdirectory(unit/core)
add_subdirectory(unit/ssc)
add_subdirectory(unit/map)
add_subdirectory(unit/plan)
add_subdirectory(unit/pipeline)
add_subdirectory(unit/sim)
add_subdirectory(integration)
include(package.cmake)
include(headers.cmake)

