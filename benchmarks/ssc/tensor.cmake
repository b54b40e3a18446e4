# Dense kernels; the shape tables are shared with the unit tests.
set(_henav_tensor_bench bench_conv2d.cpp bench_conv3d.cpp)
list(APPEND HENAV_SSC_BENCH_SOURCES ${_henav_tensor_bench})
set_property(SOURCE ${_henav_tensor_bench} APPEND PROPERTY INCLUDE_DIRECTORIES
             ${PROJECT_SOURCE_DIR}/tests)
