list(APPEND HENAV_SSC_BENCH_SOURCES
  bench_subm_conv3d.cpp
  bench_voxelize.cpp)
