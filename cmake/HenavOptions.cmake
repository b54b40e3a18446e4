# Options: all prefixed HENAV_; developer conveniences default ON only for the top-level project.
option(HENAV_BUILD_TESTS "Build the unit and integration tests" ${HENAV_MASTER_PROJECT})
option(HENAV_BUILD_CLI "Build the henav command-line program (needs CLI11)" ${HENAV_MASTER_PROJECT})
option(HENAV_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${HENAV_MASTER_PROJECT})
option(HENAV_INSTALL "Generate the install and package-export rules" ${HENAV_MASTER_PROJECT})
option(HENAV_NATIVE "Compile with -march=native (off: robots run on other CPUs than the build host)" OFF)
option(HENAV_WARNINGS_AS_ERRORS "Treat henav's own warnings as errors (never applied to consumers)" OFF)
set(HENAV_SANITIZE "" CACHE STRING "Sanitizers for henav's own targets, e.g. address;undefined")
