# filled in by the benchmarks/sim work
