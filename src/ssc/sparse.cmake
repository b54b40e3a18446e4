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
