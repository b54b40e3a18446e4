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
  # linear_f32_avx512: the row kernel of the sparse MLPs (VFE here, SGFE in graph.cmake)
  set(_avx512 kernels/avx512/subm_conv3d_f32_avx512.cpp kernels/avx512/linear_f32_avx512.cpp
      kernels/avx512/voxelize_f32_avx512.cpp)
  list(APPEND HENAV_SSC_SOURCES ${_avx512})
  henav_ssc_isa_sources(avx512 ${_avx512})
  set_property(SOURCE sparse_subm_conv3d.cpp sparse_vfe.cpp sparse_voxelize.cpp APPEND PROPERTY COMPILE_DEFINITIONS HENAV_SSC_X86_KERNELS=1)
endif()
