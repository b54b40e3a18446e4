# filled in by the tests/unit/sim work
