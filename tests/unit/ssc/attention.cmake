# Attention ops: criss-cross attention, channel attention, SCB-Fusion, fused head + argmax.
list(APPEND HENAV_SSC_TEST_SOURCES
  test_cca.cpp
  test_channel_attention.cpp
  test_scb_fusion.cpp
  test_head_argmax.cpp)
