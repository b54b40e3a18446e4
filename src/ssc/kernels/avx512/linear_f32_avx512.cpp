// AVX-512 row-wise linear layer y = act(x W^T + b) for the sparse ops' small MLPs (SGFE): any
// width, the last 16-lane block masked. Intrinsics only (this file has AVX-512 flags; no Eigen).
// Tiles of 6 (or 4) rows x up to 64 outputs live in 24 (16) zmm accumulators; W is packed [in][out].
// GCC 12 flags its own AVX-512 min/max/roundscale/scalef intrinsics (_mm512_undefined_ps inside)
// as maybe-uninitialized; the warning is about the header, not this code.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

#include <cstdint>

#include "henav/ssc/detail/sparse_kernels.hpp"

#if defined(__clang__)
#define HENAV_LINEAR_UNROLL _Pragma("clang loop unroll(full)")
#elif defined(__GNUC__)
#define HENAV_LINEAR_UNROLL _Pragma("GCC unroll 16")
#else
#define HENAV_LINEAR_UNROLL
#endif

namespace henav::ssc::detail {
namespace {

// exp(x) to ~1 ulp: x = n ln2 + r, |r| <= ln2 / 2, degree-7 Taylor polynomial, scalef by 2^n.
inline __m512 exp_ps(__m512 x) noexcept {
  x = _mm512_min_ps(_mm512_max_ps(x, _mm512_set1_ps(-87.0f)), _mm512_set1_ps(88.0f));
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375f), x);  // ln2 split in two parts
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4f), r);
  __m512 p = _mm512_set1_ps(1.0f / 5040.0f);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 720.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 120.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 24.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 6.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(0.5f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f));
  return _mm512_scalef_ps(p, n);
}

// Every loop over the register tile is unrolled: GCC otherwise keeps acc in a stack array and
// stores all of it back on every input step (measured: 2/3 of SGFE's time in those stores).
template <int NB, int NR>
inline void tile(const float* x, std::int64_t ldx, int in, const float* wt, const float* b, int out, float* y,
                 std::int64_t ldy, int col0, int act) noexcept {
  __mmask16 m[NB];
  HENAV_LINEAR_UNROLL
  for (int k = 0; k < NB; ++k) {
    const int left = out - col0 - 16 * k;
    m[k] = left >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << left) - 1u);
  }
  __m512 acc[NR][NB];
  HENAV_LINEAR_UNROLL
  for (int k = 0; k < NB; ++k) {
    const __m512 bv = b ? _mm512_maskz_loadu_ps(m[k], b + col0 + 16 * k) : _mm512_set1_ps(0.0f);
    HENAV_LINEAR_UNROLL
    for (int r = 0; r < NR; ++r) acc[r][k] = bv;
  }
  for (int i = 0; i < in; ++i) {
    __m512 wv[NB];
    HENAV_LINEAR_UNROLL
    for (int k = 0; k < NB; ++k) wv[k] = _mm512_maskz_loadu_ps(m[k], wt + static_cast<std::int64_t>(i) * out + col0 + 16 * k);
    HENAV_LINEAR_UNROLL
    for (int r = 0; r < NR; ++r) {
      const __m512 xv = _mm512_set1_ps(x[r * ldx + i]);
      HENAV_LINEAR_UNROLL
      for (int k = 0; k < NB; ++k) acc[r][k] = _mm512_fmadd_ps(xv, wv[k], acc[r][k]);
    }
  }
  const __m512 zero = _mm512_set1_ps(0.0f);
  HENAV_LINEAR_UNROLL
  for (int r = 0; r < NR; ++r)
    HENAV_LINEAR_UNROLL
    for (int k = 0; k < NB; ++k) {
      __m512 v = acc[r][k];
      if (act == 1) v = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(v, zero, _CMP_GT_OQ), v);
      if (act == 2) {  // sigmoid
        const __m512 one = _mm512_set1_ps(1.0f);
        v = _mm512_div_ps(one, _mm512_add_ps(one, exp_ps(_mm512_sub_ps(zero, v))));
      }
      _mm512_mask_storeu_ps(y + r * ldy + col0 + 16 * k, m[k], v);
    }
}

template <int NR>
inline void row_tile(const float* x, std::int64_t ldx, int in, const float* wt, const float* b, int out, float* y,
                     std::int64_t ldy, int act) noexcept {
  int col = 0;
  for (; col + 64 <= out; col += 64) tile<4, NR>(x, ldx, in, wt, b, out, y, ldy, col, act);
  switch ((out - col + 15) / 16) {
    case 3: tile<3, NR>(x, ldx, in, wt, b, out, y, ldy, col, act); break;
    case 2: tile<2, NR>(x, ldx, in, wt, b, out, y, ldy, col, act); break;
    case 1: tile<1, NR>(x, ldx, in, wt, b, out, y, ldy, col, act); break;
    default: break;
  }
}

}  // namespace

void linear_rows_f32_avx512(const float* x, std::int64_t ldx, int in, const float* wt, const float* b, int out,
                            float* y, std::int64_t ldy, std::int64_t rows, int act) noexcept {
  std::int64_t r = 0;
  if (out <= 16)  // one 16-lane block: 8 rows give 8 independent FMA chains (both ports busy)
    for (; r + 8 <= rows; r += 8) tile<1, 8>(x + r * ldx, ldx, in, wt, b, out, y + r * ldy, ldy, 0, act);
  // 6 rows x 64 outputs = 24 accumulators: each weight vector loaded per input serves 6 rows.
  for (; r + 6 <= rows; r += 6) row_tile<6>(x + r * ldx, ldx, in, wt, b, out, y + r * ldy, ldy, act);
  for (; r + 4 <= rows; r += 4) row_tile<4>(x + r * ldx, ldx, in, wt, b, out, y + r * ldy, ldy, act);
  for (; r < rows; ++r) row_tile<1>(x + r * ldx, ldx, in, wt, b, out, y + r * ldy, ldy, act);
}

}  // namespace henav::ssc::detail
