// AVX-512 submanifold conv for C_out % 16 == 0 (intrinsics only: this file is compiled with
// AVX-512 flags, so no Eigen here, see docs/ssc/sparse.md). Same schedule as the Eigen kernel
// (centre over rows, then each offset's pairs split across threads with a barrier between
// offsets, fixed accumulation order per output), but the gather is implicit: tiles of 6 (or 4)
// pairs x up to 64 output channels stay in 24 (16) zmm accumulators, the weight row is loaded once
// per input channel for the pairs and the output rows are read-modified-written once per tile.
#include <immintrin.h>

#include <algorithm>
#include <cstdint>
#if defined(HENAV_HAVE_OPENMP)
#include <omp.h>
#endif

#include "henav/ssc/detail/sparse_kernels.hpp"

namespace henav::ssc::detail {
namespace {

// out[p][col0 .. col0 + 16 NB) (+)= sum_i in[p][i] * w[i][col0 ..], for NP pairs.
template <int NB, int NP>
inline void tile(const float* const* in, float* const* out, const float* w, int cin, int cout, int col0,
                 bool accumulate) noexcept {
  __m512 acc[NP][NB];
  for (int p = 0; p < NP; ++p)
    for (int b = 0; b < NB; ++b)
      acc[p][b] = accumulate ? _mm512_loadu_ps(out[p] + col0 + 16 * b) : _mm512_setzero_ps();
  for (int i = 0; i < cin; ++i) {
    const float* wr = w + static_cast<std::int64_t>(i) * cout + col0;
    __m512 wv[NB];
    for (int b = 0; b < NB; ++b) wv[b] = _mm512_loadu_ps(wr + 16 * b);
    for (int p = 0; p < NP; ++p) {
      const __m512 x = _mm512_set1_ps(in[p][i]);
      for (int b = 0; b < NB; ++b) acc[p][b] = _mm512_fmadd_ps(x, wv[b], acc[p][b]);
    }
  }
  for (int p = 0; p < NP; ++p)
    for (int b = 0; b < NB; ++b) _mm512_storeu_ps(out[p] + col0 + 16 * b, acc[p][b]);
}

template <int NP>
inline void tile_cols(const float* const* in, float* const* out, const float* w, int cin, int cout,
                      bool accumulate) noexcept {
  int col = 0;
  for (; col + 64 <= cout; col += 64) tile<4, NP>(in, out, w, cin, cout, col, accumulate);
  switch ((cout - col) / 16) {
    case 3: tile<3, NP>(in, out, w, cin, cout, col, accumulate); break;
    case 2: tile<2, NP>(in, out, w, cin, cout, col, accumulate); break;
    case 1: tile<1, NP>(in, out, w, cin, cout, col, accumulate); break;
    default: break;
  }
}

// Pairs [p0, p1) of one offset: in rows ir[], out rows orow[] (null: identity rows).
void pairs(const SubmConvArgs& a, const float* w, const std::int32_t* ir, const std::int32_t* orow, std::int64_t p0,
           std::int64_t p1, bool accumulate) noexcept {
  const int cin = a.cin, cout = a.cout;
  std::int64_t p = p0;
  const float* in[6];
  float* out[6];
  auto row = [&](std::int64_t q, int j) {
    const std::int64_t i = ir ? ir[q] : q, o = orow ? orow[q] : q;
    in[j] = a.input + i * cin;
    out[j] = a.output + o * cout;
  };
  // 6 pairs x 64 channels = 24 accumulators (one output row per pair and offset, so the rows
  // of a tile never alias).
  for (; p + 6 <= p1; p += 6) {
    for (int j = 0; j < 6; ++j) row(p + j, j);
    tile_cols<6>(in, out, w, cin, cout, accumulate);
  }
  for (; p + 4 <= p1; p += 4) {
    for (int j = 0; j < 4; ++j) row(p + j, j);
    tile_cols<4>(in, out, w, cin, cout, accumulate);
  }
  for (; p < p1; ++p) {
    row(p, 0);
    tile_cols<1>(in, out, w, cin, cout, accumulate);
  }
}

// Output floats per row block of the ordered schedule (128 KiB).
constexpr std::int64_t kSubmBlockFloats = 32768;

void range(std::int64_t n, int tid, int nt, std::int64_t& b, std::int64_t& e) {
  b = n * tid / nt;
  e = n * (tid + 1) / nt;
}

// Bias, residual and activation over rows [r0, r1).
void finish_rows(const SubmConvArgs& a, std::int64_t r0, std::int64_t r1) noexcept {
  if (!a.bias && !a.residual && a.activation == 0) return;
  const int cout = a.cout;
  const __m512 zero = _mm512_setzero_ps(), slope = _mm512_set1_ps(a.negative_slope);
  for (std::int64_t r = r0; r < r1; ++r) {
    float* y = a.output + r * cout;
    for (int o = 0; o < cout; o += 16) {
      __m512 v = _mm512_loadu_ps(y + o);
      if (a.bias) v = _mm512_add_ps(v, _mm512_loadu_ps(a.bias + o));
      if (a.residual) v = _mm512_add_ps(v, _mm512_loadu_ps(a.residual + r * cout + o));
      if (a.activation == 1) v = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(v, zero, _CMP_GT_OQ), v);  // max_ps trips a GCC 12 warning
      if (a.activation == 2) {
        const __mmask16 neg = _mm512_cmp_ps_mask(v, zero, _CMP_LE_OQ);
        v = _mm512_mask_mul_ps(v, neg, v, slope);
      }
      _mm512_storeu_ps(y + o, v);
    }
  }
}

// Threads own equal ranges of output rows for the centre (identity) pass and the epilogue. Per
// offset, either each thread takes the pairs that write into its own rows, block by block of
// rows (by_rows: the rulebook's outputs ascend per offset, found by binary search, so no barrier
// is needed; 26 per conv otherwise, and with sleeping OpenMP waits each costs a wake-up), or the
// offset's pairs are split evenly with a barrier between offsets (any rulebook). Either way each
// output's offsets add in the same order, so the result does not depend on the split.
void body(const SubmConvArgs& a, int tid, int nt, bool by_rows) noexcept {
  const Rulebook& rb = *a.rulebook;
  const int cout = a.cout, centre = rb.centre();
  const std::int64_t wsz = static_cast<std::int64_t>(a.cin) * cout;
  std::int64_t r0, r1;
  range(a.rows, tid, nt, r0, r1);
  if (by_rows) {
    // Blocks of output rows small enough to stay in L2 while all offsets add into them (one
    // pass over the whole range per offset read and wrote every output row from memory 27
    // times).
    const std::int64_t block = std::max<std::int64_t>(64, kSubmBlockFloats / cout);
    for (std::int64_t b0 = r0; b0 < r1; b0 += block) {
      const std::int64_t b1 = std::min(r1, b0 + block);
      pairs(a, a.weight + centre * wsz, nullptr, nullptr, b0, b1, false);  // centre: identity, writes
      for (int k = 0; k < rb.kernel_volume(); ++k) {
        const std::int64_t n = rb.pair_count(k);
        if (k == centre || n == 0) continue;
        const std::int32_t* out = rb.out_rows(k);
        const std::int64_t p0 = std::lower_bound(out, out + n, b0) - out;
        const std::int64_t p1 = std::lower_bound(out + p0, out + n, b1) - out;
        pairs(a, a.weight + k * wsz, rb.in_rows(k), out, p0, p1, true);
      }
      finish_rows(a, b0, b1);
    }
    return;
  }
  pairs(a, a.weight + centre * wsz, nullptr, nullptr, r0, r1, false);  // centre: identity, writes
  for (int k = 0; k < rb.kernel_volume(); ++k) {
    const std::int64_t n = rb.pair_count(k);
    if (k == centre || n == 0) continue;
    std::int64_t p0, p1;
#if defined(HENAV_HAVE_OPENMP)
    if (nt > 1) {
#pragma omp barrier
    }
#endif
    range(n, tid, nt, p0, p1);
    pairs(a, a.weight + k * wsz, rb.in_rows(k), rb.out_rows(k), p0, p1, true);
  }
#if defined(HENAV_HAVE_OPENMP)
  if (nt > 1) {
#pragma omp barrier
  }
#endif
  finish_rows(a, r0, r1);
}

}  // namespace

void subm_conv3d_f32_avx512(const SubmConvArgs& a, int threads) noexcept {
  const int nt = std::max(1, threads);
  const bool by_rows = a.rulebook->outputs_ascending();
#if defined(HENAV_HAVE_OPENMP)
  if (nt > 1) {
#pragma omp parallel num_threads(nt)
    body(a, omp_get_thread_num(), omp_get_num_threads(), by_rows);
    return;
  }
#endif
  body(a, 0, 1, by_rows);
}

}  // namespace henav::ssc::detail
