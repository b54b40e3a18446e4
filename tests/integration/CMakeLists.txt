# filled in by the tests/integration work
