# filled in by the src/sim work
