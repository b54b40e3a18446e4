# filled in by the src/cli work
