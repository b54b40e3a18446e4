# Dense tensors, the activation arena and the dense kernels (conv, pooling, upsampling, ...).
list(APPEND HENAV_SSC_SOURCES
  tensor.cpp
  arena.cpp
  tensor_conv.cpp
  tensor_elementwise.cpp
  kernels/ref/conv2d.cpp)

# The SIMD variants exist only for x86-64 with GCC/Clang; elsewhere the dispatcher uses the
# reference kernels (tensor_conv.cpp sees HENAV_SSC_X86_KERNELS only when they are built).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_henav_tensor_avx512 kernels/avx512/conv2d_f32_avx512.cpp)
  set(_henav_tensor_avx2 kernels/avx2/conv2d_f32_avx2.cpp)
  list(APPEND HENAV_SSC_SOURCES ${_henav_tensor_avx512} ${_henav_tensor_avx2})
  henav_ssc_isa_sources(avx512 ${_henav_tensor_avx512})
  henav_ssc_isa_sources(avx2 ${_henav_tensor_avx2})
  set_property(SOURCE tensor_conv.cpp APPEND PROPERTY COMPILE_DEFINITIONS HENAV_SSC_X86_KERNELS=1)
endif()
