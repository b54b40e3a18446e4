# filled in by the src/map work
