# Dense tensors, arena and dense kernels.
list(APPEND HENAV_SSC_TEST_SOURCES
  test_tensor.cpp
  test_conv2d.cpp
  test_conv3d.cpp
  test_elementwise.cpp)
