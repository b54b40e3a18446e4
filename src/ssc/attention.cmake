# Attention area of henav::ssc: criss-cross attention, channel attention, SCB-Fusion and the
# fused output head (include/henav/ssc/ops/{criss_cross_attention,channel_attention,
# scb_fusion,head_argmax}.hpp, docs/ssc/ops.md).
list(APPEND HENAV_SSC_SOURCES
  attention_cca.cpp
  attention_channel.cpp
  attention_scb.cpp
  attention_head.cpp
  kernels/ref/cca_ref.cpp)

if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_henav_att_avx512 kernels/avx512/cca_f32_avx512.cpp kernels/avx512/head_argmax_f64_avx512.cpp
                        kernels/avx512/head_argmax_f32_avx512.cpp)
  set(_henav_att_avx2 kernels/avx2/cca_f32_avx2.cpp)
  list(APPEND HENAV_SSC_SOURCES ${_henav_att_avx512} ${_henav_att_avx2})
  henav_ssc_isa_sources(avx512 ${_henav_att_avx512})
  henav_ssc_isa_sources(avx2 ${_henav_att_avx2})
  set_property(SOURCE attention_cca.cpp attention_head.cpp APPEND PROPERTY COMPILE_DEFINITIONS
               HENAV_SSC_X86_KERNELS=1)
endif()
