# filled in by the benchmarks/map work
