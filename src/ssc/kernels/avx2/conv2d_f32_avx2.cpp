// conv_f32_avx2_direct: the same direct convolution as the AVX-512 variant with two ymm per
// 16-channel block; 16 ymm registers allow 12 accumulators (1 block x 6 pixels or 2 x 3).
#include <immintrin.h>

#include "henav/ssc/detail/conv_direct_impl.hpp"
#include "henav/ssc/detail/conv_winograd_impl.hpp"

namespace henav::ssc::detail {
namespace {

struct Avx2 {
  using V = __m256;
  static constexpr int kLanes = 8;
  static constexpr int kVecsPerBlock = 2;
  static constexpr int kMaxOb = 2;
  static constexpr int pixels_for(int ob) { return ob == 1 ? 6 : 3; }
  static V load(const float* p) noexcept { return _mm256_load_ps(p); }
  static void store(float* p, V v) noexcept { _mm256_store_ps(p, v); }
  static V broadcast(const float* p) noexcept { return _mm256_broadcast_ss(p); }
  static V set1(float s) noexcept { return _mm256_set1_ps(s); }
  static V fma(V a, V b, V c) noexcept { return _mm256_fmadd_ps(a, b, c); }
  static V add(V a, V b) noexcept { return _mm256_add_ps(a, b); }
  static V sub(V a, V b) noexcept { return _mm256_sub_ps(a, b); }
  static V mul(V a, V b) noexcept { return _mm256_mul_ps(a, b); }
  static V relu(V v) noexcept { return _mm256_max_ps(v, _mm256_setzero_ps()); }
  static V leaky(V v, V s) noexcept {
    const V neg = _mm256_cmp_ps(v, _mm256_setzero_ps(), _CMP_LT_OQ);
    return _mm256_blendv_ps(v, _mm256_mul_ps(v, s), neg);
  }
};

}  // namespace

void conv_f32_avx2_direct(const ConvProblem& p, const TensorView& in, const TensorView& out,
                          int threads) noexcept {
  conv_direct::run<Avx2>(p, in, out, threads);
}

}  // namespace henav::ssc::detail

namespace henav::ssc::detail {
void conv2d_f32_avx2_winograd2x2(const ConvProblem& p, const TensorView& in, const TensorView& out,
                                 int threads) noexcept {
  conv_winograd::run<Avx2, 2>(p, in, out, threads);
}
void conv2d_f32_avx2_winograd4x4(const ConvProblem& p, const TensorView& in, const TensorView& out,
                                 int threads) noexcept {
  conv_winograd::run<Avx2, 4>(p, in, out, threads);
}
}  // namespace henav::ssc::detail
