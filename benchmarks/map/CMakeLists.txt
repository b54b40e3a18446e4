henav_add_benchmark(henav_map_bench
  SOURCES bench_local_map.cpp
  LIBS henav::map)
