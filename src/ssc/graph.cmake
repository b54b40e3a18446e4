# Graph area of henav::ssc: the SGFE op and the LBSCNet graph + inference API
# (include/henav/ssc/lbscnet.hpp, include/henav/ssc/ops/sgfe.hpp, docs/ssc/lbscnet.md).
list(APPEND HENAV_SSC_SOURCES
  graph_sgfe.cpp
  graph_lbscnet_config.cpp
  graph_lbscnet.cpp
  graph_lbscnet_api.cpp)

if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # kernels/avx512/linear_f32_avx512.cpp (SGFE's linears) is listed in sparse.cmake
  set_property(SOURCE graph_sgfe.cpp APPEND PROPERTY COMPILE_DEFINITIONS HENAV_SSC_X86_KERNELS=1)
endif()
