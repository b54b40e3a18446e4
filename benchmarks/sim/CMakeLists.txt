henav_add_benchmark(henav_sim_bench
  SOURCES bench_sim.cpp
  LIBS henav::sim)
