# Graph area: the whole LBSCNet frame. Its own program (own main: a serve mode for
# tools/bench_vs_torch.py), not part of henav_ssc_bench.
add_executable(henav_lbscnet_bench bench_lbscnet.cpp)
target_link_libraries(henav_lbscnet_bench PRIVATE henav::ssc benchmark::benchmark)
target_compile_definitions(henav_lbscnet_bench PRIVATE
  HENAV_LBSCNET_BENCH_DATA="${PROJECT_SOURCE_DIR}/tests/data/lbscnet")
henav_setup_target(henav_lbscnet_bench)
if(HENAV_BUILD_TESTS)
  add_test(NAME bench.smoke.henav_lbscnet_bench COMMAND henav_lbscnet_bench --benchmark_min_time=0.01)
  set_tests_properties(bench.smoke.henav_lbscnet_bench PROPERTIES LABELS slow)
endif()
