henav_add_test_executable(henav_map_tests
  SOURCES test_local_map.cpp test_fusion.cpp test_window.cpp test_prediction.cpp test_map_io.cpp
          test_collision.cpp test_esdf.cpp
  LIBS henav::map octomap octomath)  # octomap: the tests read .bt files back with OctoMap itself
