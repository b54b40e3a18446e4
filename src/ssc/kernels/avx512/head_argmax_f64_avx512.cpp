// head_logits_f64_avx512: logits of `pixels` BEV cells for the fused head (head_argmax.hpp),
// accumulated in double in the reference order (bias, then channels 0..C-1). A float x float
// product is exact in double, so each FMA rounds exactly like the reference's `acc += w * x`.
// (maskz forms: the unmasked conversion expands to _mm256_undefined_ps, which GCC 12 flags.)
// Register tile: 4 vectors of 8 outputs x 6 cells. Intrinsics only, helpers internal.
#include <immintrin.h>

#include <cstddef>

namespace henav::ssc::detail {
namespace {

template <int P>
void tile(const double* wt, const double* bias, int cin, int opad, const double* xg, int o0,
          float* logits) noexcept {
  __m512d acc[P][4];
  for (int p = 0; p < P; ++p)
    for (int v = 0; v < 4; ++v) acc[p][v] = _mm512_load_pd(bias + o0 + 8 * v);
  for (int ci = 0; ci < cin; ++ci) {
    const double* w = wt + static_cast<std::size_t>(ci) * opad + o0;
    const __m512d w0 = _mm512_load_pd(w), w1 = _mm512_load_pd(w + 8), w2 = _mm512_load_pd(w + 16),
                  w3 = _mm512_load_pd(w + 24);
    for (int p = 0; p < P; ++p) {
      const __m512d xv = _mm512_set1_pd(xg[static_cast<std::size_t>(p) * cin + ci]);
      acc[p][0] = _mm512_fmadd_pd(w0, xv, acc[p][0]);
      acc[p][1] = _mm512_fmadd_pd(w1, xv, acc[p][1]);
      acc[p][2] = _mm512_fmadd_pd(w2, xv, acc[p][2]);
      acc[p][3] = _mm512_fmadd_pd(w3, xv, acc[p][3]);
    }
  }
  for (int p = 0; p < P; ++p)
    for (int v = 0; v < 4; ++v)
      _mm256_storeu_ps(logits + static_cast<std::size_t>(p) * opad + o0 + 8 * v, _mm512_maskz_cvtpd_ps(static_cast<__mmask8>(0xFF), acc[p][v]));
}

}  // namespace

// opad % 32 == 0; wt, bias 64-byte aligned; logits [pixels][opad].
void head_logits_f64_avx512(const double* wt, const double* bias, int cin, int opad,
                            const double* xg, int pixels, float* logits) noexcept {
  for (int o0 = 0; o0 < opad; o0 += 32) {
    int p = 0;
    for (; p + 6 <= pixels; p += 6)
      tile<6>(wt, bias, cin, opad, xg + static_cast<std::size_t>(p) * cin, o0,
              logits + static_cast<std::size_t>(p) * opad);
    for (; p < pixels; ++p)
      tile<1>(wt, bias, cin, opad, xg + static_cast<std::size_t>(p) * cin, o0,
              logits + static_cast<std::size_t>(p) * opad);
  }
}

}  // namespace henav::ssc::detail
