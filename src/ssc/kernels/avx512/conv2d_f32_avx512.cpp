// conv_f32_avx512_direct: direct stride-1 convolution (2-D and 3-D) on Nc16hw / Nc16dhw.
// One zmm holds the 16 channels of a block; up to 4 output blocks x 6 pixels (24 zmm
// accumulators, >= 8 needed to hide the 4-cycle FMA latency on Zen 5), input values are
// broadcast from memory straight into the FMA.
#include <immintrin.h>

#include "henav/ssc/detail/conv_direct_impl.hpp"
#include "henav/ssc/detail/conv_winograd_impl.hpp"

namespace henav::ssc::detail {
namespace {

struct Avx512 {
  using V = __m512;
  static constexpr int kLanes = 16;
  static constexpr int kVecsPerBlock = 1;
  static constexpr int kMaxOb = 4;
  static constexpr int pixels_for(int ob) { return ob == 1 ? 24 : ob == 2 ? 12 : ob == 3 ? 8 : 6; }
  static V load(const float* p) noexcept { return _mm512_load_ps(p); }
  static void store(float* p, V v) noexcept { _mm512_store_ps(p, v); }
  static V broadcast(const float* p) noexcept { return _mm512_set1_ps(*p); }
  static V set1(float s) noexcept { return _mm512_set1_ps(s); }
  static V fma(V a, V b, V c) noexcept { return _mm512_fmadd_ps(a, b, c); }
  static V add(V a, V b) noexcept { return _mm512_add_ps(a, b); }
  static V sub(V a, V b) noexcept { return _mm512_sub_ps(a, b); }
  static V mul(V a, V b) noexcept { return _mm512_mul_ps(a, b); }
  // Masked move rather than _mm512_max_ps: GCC 12 warns (falsely) inside max_ps's expansion.
  static V relu(V v) noexcept {
    return _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(v, _mm512_setzero_ps(), _CMP_GT_OQ), v);
  }
  static V leaky(V v, V s) noexcept {
    const __mmask16 neg = _mm512_cmp_ps_mask(v, _mm512_setzero_ps(), _CMP_LT_OQ);
    return _mm512_mask_mul_ps(v, neg, v, s);
  }
};

}  // namespace

void conv_f32_avx512_direct(const ConvProblem& p, const TensorView& in, const TensorView& out,
                            int threads) noexcept {
  conv_direct::run<Avx512>(p, in, out, threads);
}

}  // namespace henav::ssc::detail

namespace henav::ssc::detail {
void conv2d_f32_avx512_winograd2x2(const ConvProblem& p, const TensorView& in, const TensorView& out,
                                   int threads) noexcept {
  conv_winograd::run<Avx512, 2>(p, in, out, threads);
}
void conv2d_f32_avx512_winograd4x4(const ConvProblem& p, const TensorView& in, const TensorView& out,
                                   int threads) noexcept {
  conv_winograd::run<Avx512, 4>(p, in, out, threads);
}
}  // namespace henav::ssc::detail
