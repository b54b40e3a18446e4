list(APPEND HENAV_SSC_TEST_SOURCES
  test_sparse_tensor.cpp
  test_rulebook.cpp
  test_subm_conv3d.cpp
  test_voxelize.cpp
  test_vfe.cpp
  test_bev_projection.cpp)
