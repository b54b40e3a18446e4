#pragma once
// Internal: the fused criss-cross attention, written once over a SIMD traits class S and
// instantiated by cca_f32_avx512.cpp / cca_f32_avx2.cpp. Everything here has internal linkage
// (anonymous namespace) and uses no inline library functions, so the ISA-flagged translation
// units cannot leak AVX code into other objects through the one-definition rule.
//
// Data is "HCW": for each image row a [C][rs] slab (wp pixels used per channel row), so one
// vector holds S::kLanes neighbouring pixels of one channel and every step is a vertical FMA
// (no horizontal sums):
//   column energy  E[h'][w]  += Q[h][c][w]  * K[h'][c][w]
//   row energy     E[H+w'][w] += K[h][c][w'] * Q[h][c][w]        (broadcast K)
//   aggregation    O[c][w] += P[h'][w] * V[h'][c][w] + P[H+w'][w] * V[h][c][w']
// Rows are processed in blocks of kCcaRowBlock (16) so each K and V row of the column
// direction is loaded from memory once per block and used by 16 query rows; the loops are
// strip-major (L pixels of every row of the block) so the hot working set stays in L2.
#include <cstddef>

#include "cca_kernels.hpp"

#if defined(__clang__)
#define HENAV_CCA_UNROLL _Pragma("clang loop unroll(full)")
#elif defined(__GNUC__)
#define HENAV_CCA_UNROLL _Pragma("GCC unroll 16")
#else
#define HENAV_CCA_UNROLL
#endif

#if defined(__GNUC__) || defined(__clang__)
#define HENAV_CCA_PREFETCH(addr) __builtin_prefetch(addr)
#else
#define HENAV_CCA_PREFETCH(addr)
#endif

namespace henav::ssc::detail {
namespace {

// Channels (column energies) or key rows (column aggregation) per pass over a strip.
constexpr int kCcaChunk = 32;

template <class S>
struct CcaImpl {
  using V = typename S::V;
  static constexpr int L = S::kLanes;

  const CcaProblem& p;
  std::size_t slab;  // floats between the Q, K and V slabs (padded, cca_slab_floats)

  const float* xrow(int r) const { return p.xs + static_cast<std::size_t>(r) * p.c * p.rs; }
  float* q(int r) const { return p.qkv + static_cast<std::size_t>(r) * 3 * slab; }
  const float* k(int r) const { return p.qkv + (static_cast<std::size_t>(r) * 3 + 1) * slab; }
  const float* v(int r) const { return p.qkv + (static_cast<std::size_t>(r) * 3 + 2) * slab; }

  // ---- projections: qkv[r] = Wqkv x[r] + b, tile of M outputs x 2 vectors
  template <int M>
  void proj_tile(int r, int o) const {
    const int C = p.c, wp = p.wp, rs = p.rs;
    const float* x = xrow(r);
    const float* w = p.wqkv + static_cast<std::size_t>(o) * C;
    float* out[M];  // output o + m is channel (o + m) % C of slab (o + m) / C (Q, K or V)
    HENAV_CCA_UNROLL
    for (int m = 0; m < M; ++m)
      out[m] = q(r) + static_cast<std::size_t>((o + m) / C) * slab + static_cast<std::size_t>((o + m) % C) * rs;
    for (int x0 = 0; x0 < wp; x0 += 2 * L) {
      V acc[M][2];
      HENAV_CCA_UNROLL
      for (int m = 0; m < M; ++m) acc[m][0] = acc[m][1] = S::set1(p.bqkv[o + m]);
      for (int ci = 0; ci < C; ++ci) {
        const V a = S::load(x + static_cast<std::size_t>(ci) * rs + x0);
        const V b = S::load(x + static_cast<std::size_t>(ci) * rs + x0 + L);
        HENAV_CCA_UNROLL
        for (int m = 0; m < M; ++m) {
          const V wm = S::set1(w[static_cast<std::size_t>(m) * C + ci]);
          acc[m][0] = S::fma(wm, a, acc[m][0]);
          acc[m][1] = S::fma(wm, b, acc[m][1]);
        }
      }
      HENAV_CCA_UNROLL
      for (int m = 0; m < M; ++m) {
        S::store(out[m] + x0, acc[m][0]);
        S::store(out[m] + x0 + L, acc[m][1]);
      }
    }
  }
  void project(int r) const {
    const int O = 3 * p.c;
    int o = 0;
    for (; o + 6 <= O; o += 6) proj_tile<6>(r, o);
    for (; o < O; ++o) proj_tile<1>(r, o);
  }

  // ---- column energies for R query rows r0.. against key rows j..j+J of the same image,
  // channels [c0, c1): starts from zero for the first chunk, else adds onto the stored sums
  // (the same FMA sequence as one pass over all channels, so the result is bit-identical).
  template <int R, int J>
  void col_energy(int r0, int jrow0, int j, int x0, int c0, int c1, float* e, std::size_t estride) const {
    const int rs = p.rs;
    V acc[R][J];
    HENAV_CCA_UNROLL
    for (int a = 0; a < R; ++a)
      HENAV_CCA_UNROLL
      for (int b = 0; b < J; ++b)
        acc[a][b] = c0 == 0 ? S::zero() : S::load(e + a * estride + static_cast<std::size_t>(j + b) * rs + x0);
    // The next key group's rows (this group's own rows where none follows) are fetched while
    // this one runs: they are used two calls on, after the second sub-block's.
    const float* kn[J];
    HENAV_CCA_UNROLL
    for (int b = 0; b < J; ++b) kn[b] = k(jrow0 + (j + J + b < p.h ? j + J + b : j + b));
    for (int c = c0; c < c1; ++c) {
      const std::size_t off = static_cast<std::size_t>(c) * rs + x0;
      V kv[J];  // the key vectors stay in registers, each query vector is loaded once: R x J + J + 1
      HENAV_CCA_UNROLL
      for (int b = 0; b < J; ++b) kv[b] = S::load(k(jrow0 + j + b) + off);
      HENAV_CCA_UNROLL
      for (int b = 0; b < J; ++b) HENAV_CCA_PREFETCH(kn[b] + off);
      HENAV_CCA_UNROLL
      for (int a = 0; a < R; ++a) {
        const V qv = S::load(q(r0 + a) + off);
        HENAV_CCA_UNROLL
        for (int b = 0; b < J; ++b) acc[a][b] = S::fma(qv, kv[b], acc[a][b]);
      }
    }
    HENAV_CCA_UNROLL
    for (int a = 0; a < R; ++a)
      HENAV_CCA_UNROLL
      for (int b = 0; b < J; ++b)
        S::store(e + a * estride + static_cast<std::size_t>(j + b) * rs + x0, acc[a][b]);
  }

  // ---- row energies of one row r: E[H + w'][x] for w' = j..j+J
  template <int J>
  void row_energy(int r, int j, int x0, float* e) const {
    const int C = p.c, rs = p.rs, H = p.h;
    const float* qr = q(r) + x0;
    const float* kr = k(r) + j;
    V acc[J][2];
    HENAV_CCA_UNROLL
    for (int b = 0; b < J; ++b) acc[b][0] = acc[b][1] = S::zero();
    for (int c = 0; c < C; ++c) {
      const std::size_t off = static_cast<std::size_t>(c) * rs;
      const V q0 = S::load(qr + off), q1 = S::load(qr + off + L);
      HENAV_CCA_UNROLL
      for (int b = 0; b < J; ++b) {
        const V kb = S::set1(kr[off + b]);
        acc[b][0] = S::fma(kb, q0, acc[b][0]);
        acc[b][1] = S::fma(kb, q1, acc[b][1]);
      }
    }
    HENAV_CCA_UNROLL
    for (int b = 0; b < J; ++b) {
      S::store(e + static_cast<std::size_t>(H + j + b) * rs + x0, acc[b][0]);
      S::store(e + static_cast<std::size_t>(H + j + b) * rs + x0 + L, acc[b][1]);
    }
  }

  // ---- softmax over the H + W energies of each pixel (lane); writes exp(e - max) in place
  // and 1 / sum into inv.
  void softmax(float* e, float* inv) const {
    const int wp = p.wp, rs = p.rs, n = p.h + p.w;
    for (int x0 = 0; x0 < wp; x0 += L) {
      V m = S::load(e + x0);
      for (int j = 1; j < n; ++j) m = S::max(m, S::load(e + static_cast<std::size_t>(j) * rs + x0));
      V s = S::zero();
      for (int j = 0; j < n; ++j) {
        float* pj = e + static_cast<std::size_t>(j) * rs + x0;
        const V ex = S::exp(S::sub(S::load(pj), m));
        S::store(pj, ex);
        s = S::add(s, ex);
      }
      S::store(inv + x0, S::div(S::set1(1.0f), s));
    }
  }

  // ---- column aggregation for R rows, channels c..c+CB, one strip of L pixels at x0, key
  // rows [j0, j1): O[c][x] += sum_h' P[h'][x] V[h'][c][x] (unnormalised) in the rows' Q slabs,
  // from zero for the first chunk (same FMA sequence as one pass: bit-identical).
  template <int R, int CB>
  void col_aggregate(int r0, int jrow0, int c, int x0, int j0, int j1, const float* e, std::size_t estride) const {
    const int rs = p.rs;
    V acc[R][CB];
    HENAV_CCA_UNROLL
    for (int a = 0; a < R; ++a)
      HENAV_CCA_UNROLL
      for (int b = 0; b < CB; ++b)
        acc[a][b] = j0 == 0 ? S::zero() : S::load(q(r0 + a) + static_cast<std::size_t>(c + b) * rs + x0);
    // The next channel group's value lines (used by the next call with the same key rows) are
    // fetched while this one runs.
    const int cn = c + CB + CB <= p.c ? c + CB : c;
    for (int j = j0; j < j1; ++j) {
      const float* vr = v(jrow0 + j) + static_cast<std::size_t>(c) * rs + x0;
      const float* vn = v(jrow0 + j) + static_cast<std::size_t>(cn) * rs + x0;
      V vv[CB];  // the value vectors stay in registers, each probability vector is loaded once
      HENAV_CCA_UNROLL
      for (int b = 0; b < CB; ++b) vv[b] = S::load(vr + static_cast<std::size_t>(b) * rs);
      HENAV_CCA_UNROLL
      for (int b = 0; b < CB; ++b) HENAV_CCA_PREFETCH(vn + static_cast<std::size_t>(b) * rs);
      HENAV_CCA_UNROLL
      for (int a = 0; a < R; ++a) {
        const V pv = S::load(e + a * estride + static_cast<std::size_t>(j) * rs + x0);
        HENAV_CCA_UNROLL
        for (int b = 0; b < CB; ++b) acc[a][b] = S::fma(pv, vv[b], acc[a][b]);
      }
    }
    HENAV_CCA_UNROLL
    for (int a = 0; a < R; ++a)
      HENAV_CCA_UNROLL
      for (int b = 0; b < CB; ++b)
        S::store(q(r0 + a) + static_cast<std::size_t>(c + b) * rs + x0, acc[a][b]);
  }

  // ---- row aggregation of one row, channels c..c+CB, then normalisation
  template <int CB>
  void row_aggregate(int r, int c, int x0, const float* e, const float* inv) const {
    const int rs = p.rs, H = p.h, W = p.w;
    float* o = q(r) + x0;
    const float* vr = v(r);
    V acc[CB][2];
    HENAV_CCA_UNROLL
    for (int b = 0; b < CB; ++b) {
      acc[b][0] = S::load(o + static_cast<std::size_t>(c + b) * rs);
      acc[b][1] = S::load(o + static_cast<std::size_t>(c + b) * rs + L);
    }
    for (int j = 0; j < W; ++j) {
      const float* pj = e + static_cast<std::size_t>(H + j) * rs + x0;
      const V p0 = S::load(pj), p1 = S::load(pj + L);
      HENAV_CCA_UNROLL
      for (int b = 0; b < CB; ++b) {
        const V vb = S::set1(vr[static_cast<std::size_t>(c + b) * rs + j]);
        acc[b][0] = S::fma(p0, vb, acc[b][0]);
        acc[b][1] = S::fma(p1, vb, acc[b][1]);
      }
    }
    const V i0 = S::load(inv + x0), i1 = S::load(inv + x0 + L);
    HENAV_CCA_UNROLL
    for (int b = 0; b < CB; ++b) {
      S::store(o + static_cast<std::size_t>(c + b) * rs, S::mul(acc[b][0], i0));
      S::store(o + static_cast<std::size_t>(c + b) * rs + L, S::mul(acc[b][1], i1));
    }
  }

  // ---- one block of R rows h0..h0+R-1 of image n (R = 16, 8 or 1); register tiles cover
  // RS = min(R, 8) rows, so a K or V strip loaded for the first sub-block is reused from L1.
  template <int R>
  void block(int n, int h0, float* tile) const {
    constexpr int RS = R >= 8 ? 8 : R;
    constexpr int SUBS = R / RS;
    // 8 rows x 3 = 24 accumulators + 8 row vectors where 32 registers allow (AVX-512).
    constexpr int J = RS >= 8 ? (L >= 16 ? 3 : 2) : 4;
    constexpr int CB = RS >= 8 ? (L >= 16 ? 3 : 2) : 4;
    // Row kernels: RJ keys (channels) x 2 vectors of accumulators.
    constexpr int RJ = L >= 16 ? 8 : 4;
    const int H = p.h, W = p.w, C = p.c, wp = p.wp, rs = p.rs;
    const std::size_t estride = cca_energy_stride(H, W, rs);
    float* inv = tile + R * estride;
    const int jrow0 = n * H, r0 = n * H + h0;
    // 1. column energies, strip-major, in channel chunks: a chunk of the query rows' strip
    // (kCcaChunk channels x RS rows) stays in L1 while every key row streams past it; one pass
    // over all channels per key group re-read the whole query strip from L2 each time.
    for (int x0 = 0; x0 < wp; x0 += L)
      for (int c0 = 0; c0 < C; c0 += kCcaChunk) {
        const int c1 = c0 + kCcaChunk < C ? c0 + kCcaChunk : C;
        int j = 0;
        for (; j + J <= H; j += J)
          for (int sb = 0; sb < SUBS; ++sb)
            col_energy<RS, J>(r0 + sb * RS, jrow0, j, x0, c0, c1, tile + sb * RS * estride, estride);
        for (; j < H; ++j)
          for (int sb = 0; sb < SUBS; ++sb)
            col_energy<RS, 1>(r0 + sb * RS, jrow0, j, x0, c0, c1, tile + sb * RS * estride, estride);
      }
    // 2. centre mask, row energies and the joint softmax, per row
    for (int a = 0; a < R; ++a) {
      float* ea = tile + a * estride;
      float* diag = ea + static_cast<std::size_t>(h0 + a) * rs;
      for (int x0 = 0; x0 < wp; x0 += L) S::store(diag + x0, S::neg_inf());
      // x0 outermost: a query panel (2 vectors x C) stays in L1 while all keys pass
      for (int x0 = 0; x0 < wp; x0 += 2 * L) {
        int b = 0;
        for (; b + RJ <= W; b += RJ) row_energy<RJ>(r0 + a, b, x0, ea);
        for (; b + 4 <= W; b += 4) row_energy<4>(r0 + a, b, x0, ea);
        for (; b < W; ++b) row_energy<1>(r0 + a, b, x0, ea);
      }
      softmax(ea, inv + static_cast<std::size_t>(a) * rs);
    }
    // 3. column aggregation, strip-major, in key-row chunks (the same reuse for the
    // probabilities' strip as the channel chunks give the queries above)
    for (int x0 = 0; x0 < wp; x0 += L)
      for (int j0 = 0; j0 < H; j0 += kCcaChunk) {
        const int j1 = j0 + kCcaChunk < H ? j0 + kCcaChunk : H;
        int c = 0;
        for (; c + CB <= C; c += CB)
          for (int sb = 0; sb < SUBS; ++sb)
            col_aggregate<RS, CB>(r0 + sb * RS, jrow0, c, x0, j0, j1, tile + sb * RS * estride, estride);
        for (; c < C; ++c)
          for (int sb = 0; sb < SUBS; ++sb)
            col_aggregate<RS, 1>(r0 + sb * RS, jrow0, c, x0, j0, j1, tile + sb * RS * estride, estride);
      }
    // 4. row aggregation and normalisation, per row
    for (int a = 0; a < R; ++a) {
      const float* ea = tile + a * estride;
      const float* ia = inv + static_cast<std::size_t>(a) * rs;
      // x0 outermost: a probability panel (2 vectors x W) stays in L1 while all channels pass
      for (int x0 = 0; x0 < wp; x0 += 2 * L) {
        int cc = 0;
        for (; cc + RJ <= C; cc += RJ) row_aggregate<RJ>(r0 + a, cc, x0, ea, ia);
        for (; cc + 4 <= C; cc += 4) row_aggregate<4>(r0 + a, cc, x0, ea, ia);
        for (; cc < C; ++cc) row_aggregate<1>(r0 + a, cc, x0, ea, ia);
      }
    }
  }
};

template <class S>
void cca_fused_run(const CcaProblem& p) noexcept {
  const CcaImpl<S> impl{p, cca_slab_floats(p.c, p.rs)};
  const int threads = p.threads;
  const int rows = p.n * p.h;
  // 1. projections, rows in parallel
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
  for (int r = 0; r < rows; ++r) impl.project(r);
  // 2. attention per block of rows: per image, blocks of 16 rows, then one of 8, then singles
  const int n16 = p.h / 16, n8 = (p.h % 16) / 8, n1 = p.h % 8;
  const int per_image = n16 + n8 + n1;
  const int items = p.n * per_image;
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static, 1) num_threads(threads) if (threads > 1)
#endif
  for (int t = 0; t < threads; ++t) {
    float* tile = p.tiles + static_cast<std::size_t>(t) * p.tile_floats;
    for (int i = t; i < items; i += threads) {
      const int n = i / per_image, b = i % per_image;
      if (b < n16) {
        impl.template block<16>(n, 16 * b, tile);
      } else if (b < n16 + n8) {
        impl.template block<8>(n, 16 * n16, tile);
      } else {
        impl.template block<1>(n, 16 * n16 + 8 * n8 + (b - n16 - n8), tile);
      }
    }
  }
  (void)threads;
}

}  // namespace
}  // namespace henav::ssc::detail
