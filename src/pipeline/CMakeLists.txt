henav_add_library(pipeline
  SOURCES pipeline.cpp network.cpp
  PUBLIC_DEPS henav::ssc henav::map henav::plan)
# The perception and control threads.
find_package(Threads REQUIRED)
target_link_libraries(henav_pipeline PUBLIC Threads::Threads)
