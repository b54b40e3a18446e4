henav_add_library(core
  SOURCES error.cpp log.cpp assert.cpp
  PUBLIC_DEPS Eigen3::Eigen)
