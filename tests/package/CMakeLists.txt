# filled in by the tests/package work
