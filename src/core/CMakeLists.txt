henav_add_library(core
  SOURCES error.cpp log.cpp assert.cpp crc32.cpp
  PUBLIC_DEPS Eigen3::Eigen)
