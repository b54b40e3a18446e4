# Attention ops; the shape tables are shared with the unit tests.
set(_henav_att_bench bench_cca.cpp bench_head_argmax.cpp)
list(APPEND HENAV_SSC_BENCH_SOURCES ${_henav_att_bench})
set_property(SOURCE ${_henav_att_bench} APPEND PROPERTY INCLUDE_DIRECTORIES
             ${PROJECT_SOURCE_DIR}/tests)
