# Graph area: SGFE, the LBSCNet graph and its inference API (docs/ssc/lbscnet.md).
list(APPEND HENAV_SSC_TEST_SOURCES test_sgfe.cpp test_lbscnet.cpp)
set_source_files_properties(test_lbscnet.cpp PROPERTIES
  COMPILE_DEFINITIONS "HENAV_LBSCNET_TEST_DATA=\"${PROJECT_SOURCE_DIR}/tests/data/lbscnet\"")

# Stage-by-stage comparison against a fixture directory; the live torch test drives it.
add_executable(henav_lbscnet_parity henav_lbscnet_parity.cpp)
target_link_libraries(henav_lbscnet_parity PRIVATE henav::ssc)
target_include_directories(henav_lbscnet_parity PRIVATE ${PROJECT_SOURCE_DIR}/tests)
henav_setup_target(henav_lbscnet_parity)

# Live parity: regenerate fixtures with PyTorch (full-width robot_local and semantickitti on a
# cropped grid) and compare. Exits 77 (skipped) when /usr/bin/python3 has no torch, so CI
# without torch reports it as skipped, not failed.
add_test(NAME Lbscnet.live_parity_torch
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/lbscnet/live_parity.py
                 --exe $<TARGET_FILE:henav_lbscnet_parity>)
set_tests_properties(Lbscnet.live_parity_torch PROPERTIES LABELS "torch;slow" SKIP_RETURN_CODE 77 TIMEOUT 900)
