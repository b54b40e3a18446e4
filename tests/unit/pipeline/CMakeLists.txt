if(NOT TARGET henav_pipeline OR NOT TARGET henav_sim)
  return()
endif()
henav_add_test_executable(henav_pipeline_tests
  SOURCES test_pipeline.cpp
  LIBS henav::pipeline henav::sim)
target_compile_definitions(henav_pipeline_tests PRIVATE
  HENAV_PIPELINE_TEST_WEIGHTS="${PROJECT_SOURCE_DIR}/tests/data/lbscnet/robot_local_tiny/weights.hnw")

# The shipped model (models/, docs/model.md): default lookup, Pipeline "default", C++ vs PyTorch.
if(EXISTS "${PROJECT_SOURCE_DIR}/models/lbscnet-robot-local.hnw")
  henav_add_test_executable(henav_default_model_tests
    SOURCES test_default_model.cpp
    LIBS henav::pipeline)
  target_compile_definitions(henav_default_model_tests PRIVATE
    HENAV_DEFAULT_MODEL_FIXTURE="${PROJECT_SOURCE_DIR}/tests/data/model/default_model_parity.hnw")
endif()
