#pragma once
// Internal: the direct stride-1 convolution on channel-blocked tensors, written once over a
// SIMD traits class `T` and instantiated by each ISA file (conv2d_f32_avx512.cpp,
// conv2d_f32_avx2.cpp) with that file's intrinsics. No intrinsics here, so the header stays
// self-contained for any compiler flags. No stability promise.
//
// Scheme (oneDNN-style): the micro-kernel keeps OB output-channel blocks x PW consecutive
// output pixels of one output row in registers, walks input-channel blocks x taps x the 16
// input lanes, and per lane broadcasts one input value per pixel against OB weight vectors.
// Pixels whose taps all lie inside the input run in full tiles (tile_x3 for three x taps);
// the few border pixels run one at a time with the tap range clipped. Work items are (batch,
// output-channel group, output row) and are split across threads with a static schedule, so
// each thread walks neighbouring rows and reuses them from cache; the inner channel loop is
// never split. Input channels are chunked so a chunk's weights stay in L2.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "henav/ssc/detail/conv_kernels.hpp"

namespace henav::ssc::detail::conv_direct {

inline constexpr int kB = kChannelBlock;

// Register blocking only works if the accumulator arrays are fully unrolled early enough for
// the compiler to keep them in registers (otherwise GCC spills them to the stack).
#if defined(__clang__)
#define HENAV_CONV_UNROLL _Pragma("clang loop unroll(full)")
#elif defined(__GNUC__)
#define HENAV_CONV_UNROLL _Pragma("GCC unroll 64")
#else
#define HENAV_CONV_UNROLL
#endif

struct Geometry {
  const float* in;
  float* out;
  const float* w;
  const float* bias;
  std::int64_t in_cs, out_cs, in_ns, out_ns;  // channel-block and batch strides (floats)
  int D, H, W, OD, OH, OW;
  int cbi, cbo;
  int kd, kh, kw, pd, ph, pw, dd, dh, dw;
  std::int64_t w_ob;  // floats between the weights of consecutive output blocks
  ActivationKind act;
  float slope;
};

// The accumulators of an OB x PW tile: start from the bias (first input chunk) or from the
// partial sums stored at out; after the last chunk apply the activation, then store.
template <class T, int OB, int PW>
inline void load_acc(const Geometry& g, const float* out, int ob0, bool first,
                     typename T::V (&acc)[PW][OB * T::kVecsPerBlock]) noexcept {
  using V = typename T::V;
  constexpr int kVpb = T::kVecsPerBlock;
  constexpr int kNv = OB * kVpb;
  if (first) {
    HENAV_CONV_UNROLL
    for (int v = 0; v < kNv; ++v) {
      const V b = T::load(g.bias + (ob0 + v / kVpb) * kB + (v % kVpb) * T::kLanes);
      HENAV_CONV_UNROLL
      for (int p = 0; p < PW; ++p) acc[p][v] = b;
    }
  } else {
    HENAV_CONV_UNROLL
    for (int p = 0; p < PW; ++p)
      HENAV_CONV_UNROLL
      for (int v = 0; v < kNv; ++v)
        acc[p][v] = T::load(out + (v / kVpb) * g.out_cs + p * kB + (v % kVpb) * T::kLanes);
  }
}

template <class T, int OB, int PW>
inline void store_acc(const Geometry& g, float* out, bool last,
                      typename T::V (&acc)[PW][OB * T::kVecsPerBlock]) noexcept {
  using V = typename T::V;
  constexpr int kVpb = T::kVecsPerBlock;
  constexpr int kNv = OB * kVpb;
  if (last) {
    if (g.act == ActivationKind::Relu) {
      HENAV_CONV_UNROLL
      for (int p = 0; p < PW; ++p)
        HENAV_CONV_UNROLL
        for (int v = 0; v < kNv; ++v) acc[p][v] = T::relu(acc[p][v]);
    } else if (g.act == ActivationKind::LeakyRelu) {
      const V s = T::set1(g.slope);
      HENAV_CONV_UNROLL
      for (int p = 0; p < PW; ++p)
        HENAV_CONV_UNROLL
        for (int v = 0; v < kNv; ++v) acc[p][v] = T::leaky(acc[p][v], s);
    }
  }
  HENAV_CONV_UNROLL
  for (int p = 0; p < PW; ++p)
    HENAV_CONV_UNROLL
    for (int v = 0; v < kNv; ++v)
      T::store(out + (v / kVpb) * g.out_cs + p * kB + (v % kVpb) * T::kLanes, acc[p][v]);
}

// Calls f(row, w_row) for every input block in [icb0, icb1) and tap row (kz, ky) of output row
// (n, od, oh) that lies inside the input: row is that input row's first pixel, w_row the
// weights of its kw taps for output block ob0 (kB x kB floats per tap; the next output block's
// are g.w_ob further).
template <class F>
inline void for_each_tap_row(const Geometry& g, int n, int od, int oh, int ob0, int icb0, int icb1, F&& f) {
  const int taps_hw = g.kh * g.kw;
  for (int icb = icb0; icb < icb1; ++icb) {
    const float* in_c = g.in + n * g.in_ns + icb * g.in_cs;
    const float* w_c = g.w + (std::int64_t{ob0} * g.cbi + icb) * g.kd * taps_hw * kB * kB;
    for (int kz = 0; kz < g.kd; ++kz) {
      const int iz = od + kz * g.dd - g.pd;
      if (iz < 0 || iz >= g.D) continue;
      for (int ky = 0; ky < g.kh; ++ky) {
        const int iy = oh + ky * g.dh - g.ph;
        if (iy < 0 || iy >= g.H) continue;
        f(in_c + (std::int64_t{iz} * g.H + iy) * g.W * kB,
          w_c + std::int64_t{(kz * g.kh + ky) * g.kw} * kB * kB);
      }
    }
  }
}

// One tile: output row (n, od, oh), pixels [ow0, ow0 + PW), output blocks [ob0, ob0 + OB),
// input blocks [icb0, icb1), taps kx in [kx0, kx1). first: start from bias, else accumulate
// onto the stored partial sums; last: apply the activation.
template <class T, int OB, int PW>
void tile(const Geometry& g, int n, int od, int oh, int ow0, int ob0, int icb0, int icb1,
          int kx0, int kx1, bool first, bool last) noexcept {
  using V = typename T::V;
  constexpr int kVpb = T::kVecsPerBlock;  // vectors per 16-channel block
  constexpr int kNv = OB * kVpb;
  V acc[PW][kNv];
  float* out = g.out + n * g.out_ns + ob0 * g.out_cs + (std::int64_t{od} * g.OH + oh) * g.OW * kB +
               std::int64_t{ow0} * kB;
  load_acc<T, OB, PW>(g, out, ob0, first, acc);
  for_each_tap_row(g, n, od, oh, ob0, icb0, icb1, [&](const float* row, const float* w_t) {
    for (int kx = kx0; kx < kx1; ++kx) {
      const float* px = row + std::int64_t{ow0 + kx * g.dw - g.pw} * kB;
      const float* wk = w_t + std::int64_t{kx} * kB * kB;
      HENAV_CONV_UNROLL
      for (int ci = 0; ci < kB; ++ci) {
        V wv[kNv];
        HENAV_CONV_UNROLL
        for (int v = 0; v < kNv; ++v)
          wv[v] = T::load(wk + (v / kVpb) * g.w_ob + ci * kB + (v % kVpb) * T::kLanes);
        HENAV_CONV_UNROLL
        for (int p = 0; p < PW; ++p) {
          const V b = T::broadcast(px + p * kB + ci);
          HENAV_CONV_UNROLL
          for (int v = 0; v < kNv; ++v) acc[p][v] = T::fma(wv[v], b, acc[p][v]);
        }
      }
    }
  });
  store_acc<T, OB, PW>(g, out, last, acc);
}

// Three x taps at dilation 1 (every 3x3 and 3x3x3 conv of LBSCNet but the dilated ones), one
// or two output blocks. tile() loads one broadcast per OB FMAs; here the three x-tap weight
// vectors of an input lane and block stay in registers and each input value of the row is
// broadcast once and feeds the (up to) three output pixels it touches: 3 * OB FMAs per
// broadcast. A four-block group runs as two pairs. Interior pixels only; per output the sum
// runs over lanes, then x taps (tile(): x taps, then lanes). Measured in docs/ssc/ops.md,
// "Session 17".
template <class T, int OB, int PW>
void tile_x3(const Geometry& g, int n, int od, int oh, int ow0, int ob0, int icb0, int icb1,
             bool first, bool last) noexcept {
  static_assert(T::kVecsPerBlock == 1, "one vector per channel block");
  using V = typename T::V;
  V acc[PW][OB];
  float* out = g.out + n * g.out_ns + ob0 * g.out_cs + (std::int64_t{od} * g.OH + oh) * g.OW * kB +
               std::int64_t{ow0} * kB;
  load_acc<T, OB, PW>(g, out, ob0, first, acc);
  for_each_tap_row(g, n, od, oh, ob0, icb0, icb1, [&](const float* row, const float* wk) {
    const float* px = row + std::int64_t{ow0 - g.pw} * kB;
    for (int ci = 0; ci < kB; ++ci) {
      V w[3][OB];
      HENAV_CONV_UNROLL
      for (int kx = 0; kx < 3; ++kx)
        HENAV_CONV_UNROLL
        for (int b = 0; b < OB; ++b) w[kx][b] = T::load(wk + b * g.w_ob + kx * kB * kB + ci * kB);
      HENAV_CONV_UNROLL
      for (int j = 0; j < PW + 2; ++j) {
        const V x = T::broadcast(px + j * kB + ci);
        HENAV_CONV_UNROLL
        for (int kx = 0; kx < 3; ++kx) {
          if (j - kx < 0 || j - kx >= PW) continue;
          HENAV_CONV_UNROLL
          for (int b = 0; b < OB; ++b) acc[j - kx][b] = T::fma(w[kx][b], x, acc[j - kx][b]);
        }
      }
    }
  });
  store_acc<T, OB, PW>(g, out, last, acc);
}

using TileFn = void (*)(const Geometry&, int, int, int, int, int, int, int, int, int, bool,
                        bool) noexcept;

template <class T, int OB, int... P>
constexpr std::array<TileFn, sizeof...(P)> make_table(std::integer_sequence<int, P...>) {
  return {&tile<T, OB, P + 1>...};
}

// Tile tables per OB, indexed by PW-1; T::pixels_for(OB) is the full-tile width.
template <class T, int OB>
struct Tiles {
  static constexpr int kPw = T::pixels_for(OB);
  static constexpr std::array<TileFn, kPw> kTable =
      make_table<T, OB>(std::make_integer_sequence<int, kPw>{});
};

using X3Fn = void (*)(const Geometry&, int, int, int, int, int, int, int, bool, bool) noexcept;

template <class T, int OB, int... P>
constexpr std::array<X3Fn, sizeof...(P)> make_x3_table(std::integer_sequence<int, P...>) {
  return {&tile_x3<T, OB, P + 1>...};
}

// tile_x3 by PW-1 up to its full-tile width (x3_pixels: accumulators + 3 * OB weights + one
// broadcast within 32 registers); empty where a block needs more than one vector.
constexpr int x3_pixels(int ob) noexcept { return ob == 1 ? 24 : 11; }

template <class T, int OB>
struct X3Tiles {
  static constexpr std::array<X3Fn, x3_pixels(OB)> table() {
    if constexpr (T::kVecsPerBlock == 1)
      return make_x3_table<T, OB>(std::make_integer_sequence<int, x3_pixels(OB)>{});
    else
      return {};
  }
  static constexpr std::array<X3Fn, x3_pixels(OB)> kTable = table();
};

// ob in [1, T::kMaxOb], pw in [1, max_pixels(ob)].
template <class T>
TileFn tile_fn(int ob, int pw) noexcept {
  const auto i = static_cast<std::size_t>(pw - 1);
  if constexpr (T::kMaxOb >= 4) {
    if (ob == 4) return Tiles<T, 4>::kTable[i];
    if (ob == 3) return Tiles<T, 3>::kTable[i];
  }
  if (ob == 2) return Tiles<T, 2>::kTable[i];
  return Tiles<T, 1>::kTable[i];
}

template <class T>
int max_pixels(int ob) noexcept {
  if constexpr (T::kMaxOb >= 4) {
    if (ob == 4) return Tiles<T, 4>::kPw;
    if (ob == 3) return Tiles<T, 3>::kPw;
  }
  if (ob == 2) return Tiles<T, 2>::kPw;
  return Tiles<T, 1>::kPw;
}

// A 1x1 tile (the Winograd position GEMMs and flattened 1x1 convolutions): the same
// arithmetic as tile() with taps == 1, but with one weight pointer per output block stepped
// through the input blocks and nothing else live, so the 24 accumulators, 4 weight vectors
// and a broadcast leave the compiler enough registers (tile()'s generic tap loops made GCC
// spill its address arithmetic to the stack: 45 % of peak on the Winograd GEMMs).
template <class T, int OB, int PW>
void gemm_tile(const Geometry& g, int n, int ow0, int ob0, int icb0, int icb1, bool first,
               bool last) noexcept {
  using V = typename T::V;
  constexpr int kVpb = T::kVecsPerBlock;
  constexpr int kNv = OB * kVpb;
  V acc[PW][kNv];
  float* out = g.out + n * g.out_ns + ob0 * g.out_cs + std::int64_t{ow0} * kB;
  load_acc<T, OB, PW>(g, out, ob0, first, acc);
  const float* a = g.in + n * g.in_ns + icb0 * g.in_cs + std::int64_t{ow0} * kB;
  const float* wb[OB];
  HENAV_CONV_UNROLL
  for (int b = 0; b < OB; ++b) wb[b] = g.w + (std::int64_t{ob0 + b} * g.cbi + icb0) * kB * kB;
  for (int icb = icb0; icb < icb1; ++icb) {
    HENAV_CONV_UNROLL
    for (int ci = 0; ci < kB; ++ci) {
      V wv[kNv];
      HENAV_CONV_UNROLL
      for (int v = 0; v < kNv; ++v) wv[v] = T::load(wb[v / kVpb] + ci * kB + (v % kVpb) * T::kLanes);
      HENAV_CONV_UNROLL
      for (int p = 0; p < PW; ++p) {
        const V b = T::broadcast(a + p * kB + ci);
        HENAV_CONV_UNROLL
        for (int v = 0; v < kNv; ++v) acc[p][v] = T::fma(wv[v], b, acc[p][v]);
      }
    }
    a += g.in_cs;
    HENAV_CONV_UNROLL
    for (int b = 0; b < OB; ++b) wb[b] += kB * kB;
  }
  store_acc<T, OB, PW>(g, out, last, acc);
}

using GemmFn = void (*)(const Geometry&, int, int, int, int, int, bool, bool) noexcept;

template <class T, int OB, int... P>
constexpr std::array<GemmFn, sizeof...(P)> make_gemm_table(std::integer_sequence<int, P...>) {
  return {&gemm_tile<T, OB, P + 1>...};
}

template <class T, int OB>
struct GemmTiles {
  static constexpr std::array<GemmFn, T::pixels_for(OB)> kTable =
      make_gemm_table<T, OB>(std::make_integer_sequence<int, T::pixels_for(OB)>{});
};

template <class T>
GemmFn gemm_fn(int ob, int pw) noexcept {
  const auto i = static_cast<std::size_t>(pw - 1);
  if constexpr (T::kMaxOb >= 4) {
    if (ob == 4) return GemmTiles<T, 4>::kTable[i];
    if (ob == 3) return GemmTiles<T, 3>::kTable[i];
  }
  if (ob == 2) return GemmTiles<T, 2>::kTable[i];
  return GemmTiles<T, 1>::kTable[i];
}

// Pixels [x0, x1) of a 1x1 problem (g.W the pixel count; weights, input and output laid out as
// for tile() with taps == 1), output blocks [ob0, ob0 + ob), input blocks in chunks.
template <class T>
void gemm_row(const Geometry& g, int n, int ob0, int ob, int x0, int x1, int chunk) noexcept {
  const int pw_max = max_pixels<T>(ob);
  for (int icb0 = 0; icb0 < g.cbi; icb0 += chunk) {
    const int icb1 = std::min(g.cbi, icb0 + chunk);
    for (int ow = x0; ow < x1; ow += pw_max) {
      const int pw = std::min(pw_max, x1 - ow);
      gemm_fn<T>(ob, pw)(g, n, ow, ob0, icb0, icb1, icb0 == 0, icb1 == g.cbi);
    }
  }
}

// One output row of one output-channel group, all input chunks.
template <class T>
void row(const Geometry& g, int n, int od, int oh, int ob0, int ob, int chunk) noexcept {
  const int pw_max = max_pixels<T>(ob);
  // Interior pixels: every kx tap lands inside [0, W).
  const int span = (g.kw - 1) * g.dw;
  const int lo = std::min(g.OW, g.pw);
  const int hi = std::max(lo, std::min(g.OW, g.W + g.pw - span));
  const bool x3 = T::kVecsPerBlock == 1 && g.kw == 3 && g.dw == 1;
  for (int icb0 = 0; icb0 < g.cbi; icb0 += chunk) {
    const int icb1 = std::min(g.cbi, icb0 + chunk);
    const bool first = icb0 == 0, last = icb1 == g.cbi;
    auto edge = [&](int ow) {
      // kx with 0 <= ow - pw + kx*dw <= W-1
      int kx0 = 0, kx1 = g.kw;
      while (kx0 < g.kw && ow - g.pw + kx0 * g.dw < 0) ++kx0;
      while (kx1 > kx0 && ow - g.pw + (kx1 - 1) * g.dw > g.W - 1) --kx1;
      tile_fn<T>(ob, 1)(g, n, od, oh, ow, ob0, icb0, icb1, kx0, kx1, first, last);
    };
    for (int ow = 0; ow < lo; ++ow) edge(ow);
    if (x3) {
      for (int b0 = 0; b0 < ob; b0 += 2) {
        const int sob = std::min(2, ob - b0);
        const int step = x3_pixels(sob);
        for (int ow = lo; ow < hi; ow += step) {
          const auto i = static_cast<std::size_t>(std::min(step, hi - ow) - 1);
          const X3Fn f = sob == 1 ? X3Tiles<T, 1>::kTable[i] : X3Tiles<T, 2>::kTable[i];
          f(g, n, od, oh, ow, ob0 + b0, icb0, icb1, first, last);
        }
      }
    } else {
      for (int ow = lo; ow < hi; ow += pw_max) {
        const int pw = std::min(pw_max, hi - ow);
        tile_fn<T>(ob, pw)(g, n, od, oh, ow, ob0, icb0, icb1, 0, g.kw, first, last);
      }
    }
    for (int ow = hi; ow < g.OW; ++ow) edge(ow);
  }
}

template <class T>
void run(const ConvProblem& p, const TensorView& in, const TensorView& out,
         int threads) noexcept {
  const Shape is = in.shape(), os = out.shape();
  Geometry g{};
  g.in = in.data();
  g.out = out.data();
  g.w = p.packed;
  g.bias = p.packed_bias;
  g.in_cs = in.cstride();
  g.out_cs = out.cstride();
  g.in_ns = in.nstride();
  g.out_ns = out.nstride();
  g.D = is.d, g.H = is.h, g.W = is.w;
  g.OD = os.d, g.OH = os.h, g.OW = os.w;
  g.cbi = in.channel_blocks();
  g.cbo = out.channel_blocks();
  g.kd = p.kd, g.kh = p.kh, g.kw = p.kw;
  g.pd = p.pd, g.ph = p.ph, g.pw = p.pw;
  g.dd = p.dd, g.dh = p.dh, g.dw = p.dw;
  g.w_ob = std::int64_t{g.cbi} * p.taps() * kB * kB;
  g.act = p.act.kind;
  g.slope = p.act.slope;

  // 1x1 with dense rows: one long row per plane, so short rows waste no tail tiles.
  if (p.taps() == 1 && p.pd == 0 && p.ph == 0 && p.pw == 0) {
    g.W = g.OW = is.d * is.h * is.w;
    g.D = g.OD = g.H = g.OH = 1;
  }
  constexpr int kMaxOb = T::kMaxOb;
  const int groups = (g.cbo + kMaxOb - 1) / kMaxOb;
  // The weights of one input chunk (all taps, one output group) should stay well inside L2.
  const std::int64_t per_icb =
      std::int64_t{p.taps()} * kB * kB * kMaxOb * static_cast<std::int64_t>(sizeof(float));
  const int chunk = static_cast<int>(std::max<std::int64_t>(1, (256 * 1024) / per_icb));

  // A long single row (1x1) is split into segments so both threads get work.
  const int seg = g.OH == 1 && g.OD == 1 ? std::max(1, std::min(g.OW, 1024)) : g.OW;
  const int segs = (g.OW + seg - 1) / seg;
  const std::int64_t items = std::int64_t{is.n} * groups * g.OD * g.OH * segs;
  // Item order: for 1x1 segments the output groups are innermost, so one input segment is
  // read from L2 by every group instead of streaming the whole input from DRAM per group.
  auto work = [&](std::int64_t it) {
    std::int64_t r = it;
    int s = 0, grp = 0;
    if (segs > 1) {
      grp = static_cast<int>(r % groups);
      r /= groups;
      s = static_cast<int>(r % segs);
      r /= segs;
    } else {
      s = 0;
    }
    const int oh = static_cast<int>(r % g.OH);
    r /= g.OH;
    const int od = static_cast<int>(r % g.OD);
    r /= g.OD;
    if (segs == 1) {
      grp = static_cast<int>(r % groups);
      r /= groups;
    }
    const int n = static_cast<int>(r);
    const int ob0 = grp * kMaxOb;
    const int ob = std::min(kMaxOb, g.cbo - ob0);
    if (segs == 1) {
      row<T>(g, n, od, oh, ob0, ob, chunk);
    } else {
      // Segment of a flattened 1x1 plane: no borders, so only full and tail tiles.
      gemm_row<T>(g, n, ob0, ob, s * seg, std::min(g.OW, (s + 1) * seg), chunk);
    }
  };
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
  for (std::int64_t it = 0; it < items; ++it) work(it);
#else
  (void)threads;
  for (std::int64_t it = 0; it < items; ++it) work(it);
#endif
}

}  // namespace henav::ssc::detail::conv_direct
