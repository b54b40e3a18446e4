# CLI tests: the CLI is the first consumer of the public API.
if(NOT TARGET henav_cli)
  return()
endif()

add_test(NAME cli.version COMMAND henav_cli --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "^henav ${PROJECT_VERSION}\n$"
                     LABELS integration)

add_test(NAME cli.world_is_deterministic
         COMMAND ${CMAKE_COMMAND} -DHENAV=$<TARGET_FILE:henav_cli> -P ${CMAKE_CURRENT_SOURCE_DIR}/world_twice.cmake)
set_tests_properties(cli.world_is_deterministic PROPERTIES LABELS integration)

add_test(NAME cli.bad_world_rejected COMMAND henav_cli world --world moon)
set_tests_properties(cli.bad_world_rejected PROPERTIES WILL_FAIL TRUE LABELS integration)

set(_demo_out ${CMAKE_CURRENT_BINARY_DIR}/demo)
add_test(NAME cli.demo
         COMMAND ${CMAKE_COMMAND} -DHENAV=$<TARGET_FILE:henav_cli> -DOUT=${_demo_out}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/demo.cmake)
set_tests_properties(cli.demo PROPERTIES LABELS integration)

# `henav info` on the committed weight fixture, and on damaged copies of it (exit code 2, named error).
set(_fixture ${PROJECT_SOURCE_DIR}/tests/data/weights/python_fixture.hnw)
add_test(NAME cli.info_fixture COMMAND henav_cli info ${_fixture} --verify)
set_tests_properties(cli.info_fixture PROPERTIES LABELS integration PASS_REGULAR_EXPRESSION "henav.arch")
add_test(NAME cli.info_damaged
         COMMAND ${CMAKE_COMMAND} -DHENAV=$<TARGET_FILE:henav_cli> -DFIXTURE=${_fixture}
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/damaged -P ${CMAKE_CURRENT_SOURCE_DIR}/info_damaged.cmake)
set_tests_properties(cli.info_damaged PROPERTIES LABELS integration)
