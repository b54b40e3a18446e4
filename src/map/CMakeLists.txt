henav_add_library(map
  SOURCES local_map.cpp map_io.cpp collision.cpp esdf.cpp
  PUBLIC_DEPS henav::core
  PRIVATE_DEPS octomap octomath fcl)
# OctoMap templates instantiated in henav print debug lines to stderr unless this is set.
target_compile_definitions(henav_map PRIVATE OCTOMAP_NODEBUGOUT)
