// cca_f32_avx2_fused: the fused criss-cross attention (cca_fused_impl.hpp) with 8-lane AVX2
// vectors. Intrinsics only; every helper has internal linkage.
#include <immintrin.h>

#include "../cca_fused_impl.hpp"

namespace henav::ssc::detail {
namespace {

struct Avx2 {
  using V = __m256;
  static constexpr int kLanes = 8;
  static V load(const float* p) noexcept { return _mm256_load_ps(p); }
  static void store(float* p, V v) noexcept { _mm256_store_ps(p, v); }
  static V set1(float s) noexcept { return _mm256_set1_ps(s); }
  static V zero() noexcept { return _mm256_setzero_ps(); }
  static V neg_inf() noexcept { return _mm256_set1_ps(-__builtin_inff()); }
  static V fma(V a, V b, V c) noexcept { return _mm256_fmadd_ps(a, b, c); }
  static V add(V a, V b) noexcept { return _mm256_add_ps(a, b); }
  static V sub(V a, V b) noexcept { return _mm256_sub_ps(a, b); }
  static V mul(V a, V b) noexcept { return _mm256_mul_ps(a, b); }
  static V div(V a, V b) noexcept { return _mm256_div_ps(a, b); }
  static V max(V a, V b) noexcept { return _mm256_blendv_ps(a, b, _mm256_cmp_ps(b, a, _CMP_GT_OQ)); }
  // Same scheme as the AVX-512 variant (cca_f32_avx512.cpp).
  static V exp(V x) noexcept {
    const V tiny = _mm256_cmp_ps(x, _mm256_set1_ps(-87.0f), _CMP_LT_OQ);
    x = _mm256_blendv_ps(x, _mm256_set1_ps(-87.0f), tiny);
    const V magic = _mm256_set1_ps(12582912.0f);
    const V t = _mm256_fmadd_ps(x, _mm256_set1_ps(1.44269504088896341f), magic);
    const V n = _mm256_sub_ps(t, magic);
    V r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);
    r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), r);
    V y = _mm256_set1_ps(1.9875691500e-4f);
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(1.3981999507e-3f));
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(8.3334519073e-3f));
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(4.1665795894e-2f));
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(1.6666665459e-1f));
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(5.0000001201e-1f));
    y = _mm256_fmadd_ps(y, _mm256_mul_ps(r, r), _mm256_add_ps(r, _mm256_set1_ps(1.0f)));
    const __m256i e = _mm256_slli_epi32(
        _mm256_add_epi32(_mm256_sub_epi32(_mm256_castps_si256(t), _mm256_castps_si256(magic)),
                         _mm256_set1_epi32(127)),
        23);
    return _mm256_andnot_ps(tiny, _mm256_mul_ps(y, _mm256_castsi256_ps(e)));
  }
};

}  // namespace

void cca_f32_avx2_fused(const CcaProblem& p) noexcept { cca_fused_run<Avx2>(p); }

}  // namespace henav::ssc::detail
