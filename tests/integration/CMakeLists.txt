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

# `henav sim` and `henav report` (issue 5): bad arguments exit with the documented codes and
# messages; `report` on the committed JSONL fixture prints the hand-worked table; a tiny real campaign
# writes its JSONL record and pictures (it needs run_trial and the planners, so it takes a while).
set(_trials ${PROJECT_SOURCE_DIR}/tests/data/trials)
add_test(NAME cli.sim_bad_arguments
         COMMAND ${CMAKE_COMMAND} -DHENAV=$<TARGET_FILE:henav_cli> -DBAD=${_trials}/bad.jsonl
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/bad_args.cmake)
set_tests_properties(cli.sim_bad_arguments PROPERTIES LABELS integration)
add_test(NAME cli.report_fixture
         COMMAND ${CMAKE_COMMAND} -DHENAV=$<TARGET_FILE:henav_cli> -DFIXTURE=${_trials}/small.jsonl
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/report -P ${CMAKE_CURRENT_SOURCE_DIR}/report_fixture.cmake)
set_tests_properties(cli.report_fixture PROPERTIES LABELS integration)
add_test(NAME cli.sim_tiny
         COMMAND ${CMAKE_COMMAND} -DHENAV=$<TARGET_FILE:henav_cli> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sim_tiny
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/sim_tiny.cmake)
set_tests_properties(cli.sim_tiny PROPERTIES LABELS integration TIMEOUT 600)
