if(NOT TARGET henav_pipeline OR NOT TARGET henav_sim)
  return()
endif()
henav_add_test_executable(henav_pipeline_tests
  SOURCES test_pipeline.cpp
  LIBS henav::pipeline henav::sim)
target_compile_definitions(henav_pipeline_tests PRIVATE
  HENAV_PIPELINE_TEST_WEIGHTS="${PROJECT_SOURCE_DIR}/tests/data/lbscnet/robot_local_tiny/weights.hnw")
