# A downstream project built against an installed henav (see tests/package.cmake).
cmake_minimum_required(VERSION 3.25)
project(henav_consumer LANGUAGES CXX)

set(HENAV_TEST_COMPONENTS "" CACHE STRING "Components to request; empty = all")
set(HENAV_TEST_VERSION "0.1" CACHE STRING "Version to request")

string(REPLACE "," ";" HENAV_TEST_COMPONENTS "${HENAV_TEST_COMPONENTS}")
if(HENAV_TEST_COMPONENTS)
  find_package(henav ${HENAV_TEST_VERSION} REQUIRED COMPONENTS ${HENAV_TEST_COMPONENTS})
  add_executable(consumer consumer_map.cpp)
  target_link_libraries(consumer PRIVATE henav::map)
else()
  find_package(henav ${HENAV_TEST_VERSION} REQUIRED)
  add_executable(consumer consumer_all.cpp)
  target_link_libraries(consumer PRIVATE henav::henav)
endif()
message(STATUS "henav_VERSION=${henav_VERSION}")
