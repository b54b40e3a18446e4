# Sparse area of henav::ssc: sparse tensors, rulebooks, sparse kernels (docs/ssc/sparse.md).
list(APPEND HENAV_SSC_SOURCES
  sparse_tensor.cpp
  rulebook.cpp
  sparse_subm_conv3d.cpp
  sparse_subm_conv3d_gemm.cpp
  sparse_voxelize.cpp
  sparse_vfe.cpp
  sparse_bev_projection.cpp
  kernels/ref/bev_projection_ref.cpp
  kernels/ref/subm_conv3d_ref.cpp)

if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  list(APPEND HENAV_SSC_SOURCES kernels/avx512/subm_conv3d_f32_avx512.cpp)
  henav_ssc_isa_sources(avx512 kernels/avx512/subm_conv3d_f32_avx512.cpp)
  set_property(SOURCE sparse_subm_conv3d.cpp APPEND PROPERTY COMPILE_DEFINITIONS HENAV_SSC_X86_KERNELS=1)
endif()
