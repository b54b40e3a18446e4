# Install into a staging prefix, then build and run downstream projects against it.
set(HENAV_STAGE ${PROJECT_BINARY_DIR}/stage)

add_test(NAME package.install
         COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${HENAV_STAGE})
set_tests_properties(package.install PROPERTIES FIXTURES_SETUP henav_stage LABELS package)

function(henav_add_consumer_test name)
  cmake_parse_arguments(ARG "" "" "OPTIONS" ${ARGN})
  add_test(NAME package.${name}
           COMMAND ${CMAKE_CTEST_COMMAND}
             --build-and-test ${PROJECT_SOURCE_DIR}/tests/package ${PROJECT_BINARY_DIR}/consumer-${name}
             --build-generator ${CMAKE_GENERATOR}
             --build-options -DCMAKE_PREFIX_PATH=${HENAV_STAGE} -DCMAKE_BUILD_TYPE=Release ${ARG_OPTIONS}
             --test-command consumer)
  set_tests_properties(package.${name} PROPERTIES FIXTURES_REQUIRED henav_stage LABELS package)
endfunction()

henav_add_consumer_test(consumer_all)
henav_add_consumer_test(consumer_map OPTIONS -DHENAV_TEST_COMPONENTS=map)
if(TARGET henav_ssc)
  henav_add_consumer_test(consumer_ssc OPTIONS -DHENAV_TEST_COMPONENTS=ssc)
endif()

# The config must refuse what it cannot give, with a clear message.
henav_add_consumer_test(unknown_component OPTIONS -DHENAV_TEST_COMPONENTS=map,warp_drive)
set_tests_properties(package.unknown_component PROPERTIES
  PASS_REGULAR_EXPRESSION "unknown component 'warp_drive'; valid components are: core, map")
henav_add_consumer_test(newer_minor_refused OPTIONS -DHENAV_TEST_VERSION=0.2)
set_tests_properties(package.newer_minor_refused PROPERTIES
  PASS_REGULAR_EXPRESSION "The following configuration files were considered but not accepted")

# Make/Meson users: compile and run the map consumer with only `pkg-config --cflags --libs henav`.
find_program(HENAV_PKG_CONFIG pkg-config)
if(HENAV_PKG_CONFIG)
  add_test(NAME package.pkg_config
           COMMAND ${CMAKE_COMMAND} -DPKG_CONFIG=${HENAV_PKG_CONFIG} -DSTAGE=${HENAV_STAGE}
                   -DCXX=${CMAKE_CXX_COMPILER} -DSOURCE=${PROJECT_SOURCE_DIR}/tests/package/consumer_map.cpp
                   -DOUT=${PROJECT_BINARY_DIR}/consumer-pkg-config
                   -P ${PROJECT_SOURCE_DIR}/tests/package/pkg_config.cmake)
  set_tests_properties(package.pkg_config PROPERTIES FIXTURES_REQUIRED henav_stage LABELS package)
endif()
