henav_add_test_executable(henav_core_tests
  SOURCES test_error.cpp test_log.cpp test_version.cpp test_crc32.cpp test_floor_int.cpp
  LIBS henav::core)
