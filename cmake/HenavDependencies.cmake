# Dependencies: Debian 12 packages, found through their CMake configs. OctoMap and FCL export
# un-namespaced targets, so a missing package would silently degrade to -lname; stop instead.
find_package(Eigen3 3.4 REQUIRED CONFIG)
if(NOT TARGET Eigen3::Eigen)
  message(FATAL_ERROR "henav: Eigen3::Eigen not found (Debian: apt-get install libeigen3-dev)")
endif()

find_package(octomap 1.9 REQUIRED CONFIG)
if(NOT TARGET octomap OR NOT TARGET octomath)
  message(FATAL_ERROR "henav: octomap targets not found (Debian: apt-get install liboctomap-dev)")
endif()

find_package(fcl 0.7 REQUIRED CONFIG)
if(NOT TARGET fcl)
  message(FATAL_ERROR "henav: fcl target not found (Debian: apt-get install libfcl-dev)")
endif()


if(HENAV_BUILD_CLI)
  find_package(CLI11 2.1 REQUIRED CONFIG)
  if(NOT TARGET CLI11::CLI11)
    message(FATAL_ERROR "henav: CLI11::CLI11 not found (Debian: apt-get install libcli11-dev)")
  endif()
endif()

if(HENAV_BUILD_TESTS)
  find_package(GTest REQUIRED)
  if(NOT TARGET GTest::gtest_main)
    message(FATAL_ERROR "henav: GTest::gtest_main not found (Debian: apt-get install libgtest-dev)")
  endif()
endif()

if(HENAV_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  if(NOT TARGET benchmark::benchmark)
    message(FATAL_ERROR "henav: benchmark::benchmark not found (Debian: apt-get install libbenchmark-dev)")
  endif()
endif()

# NLopt for henav::plan. find_package(NLopt) resolves to the C config; its NLopt::nlopt target
# is enough for the header-only nlopt.hpp wrapper (do not chase NLopt::nlopt_cxx).
find_package(NLopt 2.7 REQUIRED CONFIG)
if(NOT TARGET NLopt::nlopt)
  message(FATAL_ERROR "henav: NLopt::nlopt not found (Debian: apt-get install libnlopt-dev libnlopt-cxx-dev)")
endif()
