cmake_minimum_required(VERSION 3.25)
project(henav VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Navigation for aerial-ground robots in cluttered, occluded places (HE-Nav)")

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(HENAV_MASTER_PROJECT ON)
else()
  set(HENAV_MASTER_PROJECT OFF)
endif()


include(GNUInstallDirs)
include(cmake/HenavOptions.cmake)
include(cmake/HenavWarnings.cmake)
include(cmake/HenavDependencies.cmake)
include(cmake/HenavTargets.cmake)


if(HENAV_MASTER_PROJECT)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_CXX_EXTENSIONS OFF)
endif()

configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/henav/version.hpp @ONLY)

# Components in dependency order (core <- ssc; core <- map <- plan; ssc, map, plan <- pipeline <- sim). A component's
# CMakeLists creates its target only once it has content.
add_subdirectory(src/core)
add_subdirectory(src/ssc)
add_subdirectory(src/map)
add_subdirectory(src/plan)
add_subdirectory(src/pipeline)
add_subdirectory(src/sim)

# Umbrella target: every component that exists.
add_library(henav_all INTERFACE)
add_library(henav::henav ALIAS henav_all)
set_target_properties(henav_all PROPERTIES EXPORT_NAME henav)
get_property(_henav_components GLOBAL PROPERTY HENAV_COMPONENTS)
foreach(_c IN LISTS _henav_components)
  target_link_libraries(henav_all INTERFACE henav::${_c})
endforeach()

if(HENAV_BUILD_CLI)
  add_subdirectory(src/cli)
endif()

if(HENAV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(HENAV_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

if(HENAV_INSTALL)
  include(cmake/HenavInstall.cmake)
endif()
