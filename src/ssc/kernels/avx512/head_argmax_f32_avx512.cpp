// head_logits_f32_avx512: float logits of `pixels` BEV cells for the fused head's checked path
// (head_argmax.hpp): acc = bias, then one FMA per input channel 0..C-1, in that order, so the
// rounding error has the textbook bound gamma_C * (|b| + sum |w x|) that the caller checks the
// argmax margin against. Register tile: 2 vectors of 16 outputs x 12 cells (24 accumulators),
// inputs broadcast from memory. Intrinsics only, helpers internal.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

namespace henav::ssc::detail {
namespace {

#if defined(__clang__)
#define HENAV_HEAD_UNROLL _Pragma("clang loop unroll(full)")
#elif defined(__GNUC__)
#define HENAV_HEAD_UNROLL _Pragma("GCC unroll 16")
#else
#define HENAV_HEAD_UNROLL
#endif

// NV vectors of 16 outputs x P cells. 4 x 6 (the main tile) loads 4 weight vectors and 6
// broadcasts per 24 FMAs; the older 2 x 12 tile needed 14 loads for the same 24 (measured
// 54 % of peak).
template <int NV, int P>
void tile(const float* wt, const float* bias, int cin, int opad, const float* xg, int o0, float* logits) noexcept {
  __m512 acc[P][NV];
  HENAV_HEAD_UNROLL
  for (int v = 0; v < NV; ++v) {
    const __m512 b = _mm512_load_ps(bias + o0 + 16 * v);
    HENAV_HEAD_UNROLL
    for (int p = 0; p < P; ++p) acc[p][v] = b;
  }
  for (int ci = 0; ci < cin; ++ci) {
    const float* w = wt + static_cast<std::size_t>(ci) * opad + o0;
    __m512 wv[NV];
    HENAV_HEAD_UNROLL
    for (int v = 0; v < NV; ++v) wv[v] = _mm512_load_ps(w + 16 * v);
    HENAV_HEAD_UNROLL
    for (int p = 0; p < P; ++p) {
      const __m512 xv = _mm512_set1_ps(xg[static_cast<std::size_t>(p) * cin + ci]);
      HENAV_HEAD_UNROLL
      for (int v = 0; v < NV; ++v) acc[p][v] = _mm512_fmadd_ps(wv[v], xv, acc[p][v]);
    }
  }
  HENAV_HEAD_UNROLL
  for (int p = 0; p < P; ++p)
    HENAV_HEAD_UNROLL
    for (int v = 0; v < NV; ++v) _mm512_storeu_ps(logits + static_cast<std::size_t>(p) * opad + o0 + 16 * v, acc[p][v]);
}

template <int NV, int P>
void cells(const float* wt, const float* bias, int cin, int opad, const float* xg, int pixels, int o0,
           float* logits) noexcept {
  int p = 0;
  const auto at = [&](int q) { return xg + static_cast<std::size_t>(q) * cin; };
  const auto out = [&](int q) { return logits + static_cast<std::size_t>(q) * opad; };
  for (; p + P <= pixels; p += P) tile<NV, P>(wt, bias, cin, opad, at(p), o0, out(p));
  // tails of 4 and 2 cells: single cells run at a sixth of the FMA rate
  if (p + 4 <= pixels) {
    tile<NV, 4>(wt, bias, cin, opad, at(p), o0, out(p));
    p += 4;
  }
  if (p + 2 <= pixels) {
    tile<NV, 2>(wt, bias, cin, opad, at(p), o0, out(p));
    p += 2;
  }
  for (; p < pixels; ++p) tile<NV, 1>(wt, bias, cin, opad, at(p), o0, out(p));
}

}  // namespace

// opad % 32 == 0; wt [cin][opad], bias [opad] 64-byte aligned; xg [pixels][cin]; logits [pixels][opad].
void head_logits_f32_avx512(const float* wt, const float* bias, int cin, int opad, const float* xg, int pixels,
                            float* logits) noexcept {
  int o0 = 0;
  for (; o0 + 64 <= opad; o0 += 64) cells<4, 6>(wt, bias, cin, opad, xg, pixels, o0, logits);
  if (o0 < opad) cells<2, 12>(wt, bias, cin, opad, xg, pixels, o0, logits);
}

// Checked argmax of one cell, 16 z per vector (depth % 16 == 0): labels[z] = the first class
// with the largest float logit; returns false if some z's best beats its runner-up by no more
// than 2 err + 2^-21 (|best| + |second|) (the caller recomputes the cell exactly). Same rule
// as decide_checked in attention_head.cpp, with the room inflated for float arithmetic.
bool head_decide_checked_f32_avx512(const float* l, int classes, int depth, float err,
                                    std::uint8_t* labels) noexcept {
  const __m512 err2 = _mm512_set1_ps(2.0f * err * (1.0f + 0x1p-20f));
  const __m512 rel = _mm512_set1_ps(0x1p-21f * (1.0f + 0x1p-20f));
  const __m512 sign = _mm512_set1_ps(-0.0f);
  __mmask16 bad = 0;
  for (int z0 = 0; z0 < depth; z0 += 16) {
    __m512 best = _mm512_loadu_ps(l + z0);
    __m512 sec = _mm512_set1_ps(-__builtin_inff());
    __m512i idx = _mm512_setzero_si512();
    for (int k = 1; k < classes; ++k) {
      const __m512 v = _mm512_loadu_ps(l + static_cast<std::size_t>(k) * depth + z0);
      const __mmask16 gt = _mm512_cmp_ps_mask(v, best, _CMP_GT_OQ);
      const __mmask16 gs = _mm512_cmp_ps_mask(v, sec, _CMP_GT_OQ);
      sec = _mm512_mask_mov_ps(_mm512_mask_mov_ps(sec, gs, v), gt, best);
      best = _mm512_mask_mov_ps(best, gt, v);
      idx = _mm512_mask_mov_epi32(idx, gt, _mm512_set1_epi32(k));
    }
    const __m512 margin = _mm512_sub_ps(best, sec);
    const __m512 mag = _mm512_add_ps(_mm512_andnot_ps(sign, best), _mm512_andnot_ps(sign, sec));
    const __m512 room = _mm512_fmadd_ps(rel, mag, err2);
    bad |= static_cast<__mmask16>(~_mm512_cmp_ps_mask(margin, room, _CMP_GT_OQ));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(labels + z0), _mm512_maskz_cvtepi32_epi8(static_cast<__mmask16>(0xFFFF), idx));
  }
  return bad == 0;
}

}  // namespace henav::ssc::detail
