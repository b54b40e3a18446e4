henav_add_library(pipeline
  SOURCES pipeline.cpp network.cpp
  PUBLIC_DEPS henav::ssc henav::map henav::plan)
# The perception and control threads.
find_package(Threads REQUIRED)
target_link_libraries(henav_pipeline PUBLIC Threads::Threads)

# The shipped robot-local model (models/, docs/model.md): found in the source checkout by build
# trees and installed under <datadir>/henav/models (PipelineOptions::weights_path = "default").
target_compile_definitions(henav_pipeline PRIVATE
  HENAV_MODEL_SOURCE_DIR="${PROJECT_SOURCE_DIR}/models"
  HENAV_MODEL_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/henav/models")
if(HENAV_INSTALL AND EXISTS "${PROJECT_SOURCE_DIR}/models/lbscnet-robot-local.hnw")
  install(FILES "${PROJECT_SOURCE_DIR}/models/lbscnet-robot-local.hnw" "${PROJECT_SOURCE_DIR}/models/README.md"
          DESTINATION "${CMAKE_INSTALL_DATADIR}/henav/models" OPTIONAL)
endif()
