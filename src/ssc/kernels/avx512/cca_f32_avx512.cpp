// cca_f32_avx512_fused: the fused criss-cross attention (cca_fused_impl.hpp) with 16-lane
// AVX-512 vectors. Intrinsics only; every helper has internal linkage.
#include <immintrin.h>

#include "../cca_fused_impl.hpp"

namespace henav::ssc::detail {
namespace {

struct Avx512 {
  using V = __m512;
  static constexpr int kLanes = 16;
  static V load(const float* p) noexcept { return _mm512_load_ps(p); }
  static void store(float* p, V v) noexcept { _mm512_store_ps(p, v); }
  static V set1(float s) noexcept { return _mm512_set1_ps(s); }
  static V zero() noexcept { return _mm512_setzero_ps(); }
  static V neg_inf() noexcept { return _mm512_set1_ps(-__builtin_inff()); }
  static V fma(V a, V b, V c) noexcept { return _mm512_fmadd_ps(a, b, c); }
  static V add(V a, V b) noexcept { return _mm512_add_ps(a, b); }
  static V sub(V a, V b) noexcept { return _mm512_sub_ps(a, b); }
  static V mul(V a, V b) noexcept { return _mm512_mul_ps(a, b); }
  static V div(V a, V b) noexcept { return _mm512_div_ps(a, b); }
  static V max(V a, V b) noexcept { return _mm512_mask_mov_ps(a, _mm512_cmp_ps_mask(b, a, _CMP_GT_OQ), b); }
  // exp(x) for x <= 0 (softmax after the max subtraction); x < -87 (and -inf) gives 0.
  // Cody-Waite reduction x = n ln2 + r, |r| <= ln2/2, degree-6 polynomial (Cephes expf),
  // 2^n built in the exponent field. Relative error ~1e-7.
  static V exp(V x) noexcept {
    const __mmask16 tiny = _mm512_cmp_ps_mask(x, _mm512_set1_ps(-87.0f), _CMP_LT_OQ);
    x = _mm512_mask_mov_ps(x, tiny, _mm512_set1_ps(-87.0f));
    const V magic = _mm512_set1_ps(12582912.0f);  // 1.5 * 2^23: round to nearest integer
    const V t = _mm512_fmadd_ps(x, _mm512_set1_ps(1.44269504088896341f), magic);
    const V n = _mm512_sub_ps(t, magic);
    V r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375f), x);
    r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4f), r);
    V y = _mm512_set1_ps(1.9875691500e-4f);
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(1.3981999507e-3f));
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(8.3334519073e-3f));
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(4.1665795894e-2f));
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(1.6666665459e-1f));
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(5.0000001201e-1f));
    y = _mm512_fmadd_ps(y, _mm512_mul_ps(r, r), _mm512_add_ps(r, _mm512_set1_ps(1.0f)));
    // t's low mantissa bits hold n (two's complement); shift it into the exponent.
    // maskz form: the unmasked shift expands to _mm512_undefined_epi32, which GCC 12 flags.
    const __m512i e = _mm512_maskz_slli_epi32(
        static_cast<__mmask16>(0xFFFF),
        _mm512_add_epi32(_mm512_sub_epi32(_mm512_castps_si512(t), _mm512_castps_si512(magic)),
                         _mm512_set1_epi32(127)),
        23);
    return _mm512_maskz_mov_ps(static_cast<__mmask16>(~tiny), _mm512_mul_ps(y, _mm512_castsi512_ps(e)));
  }
};

}  // namespace

void cca_f32_avx512_fused(const CcaProblem& p) noexcept { cca_fused_run<Avx512>(p); }

}  // namespace henav::ssc::detail
