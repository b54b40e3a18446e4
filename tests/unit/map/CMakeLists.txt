# filled in by the tests/unit/map work
