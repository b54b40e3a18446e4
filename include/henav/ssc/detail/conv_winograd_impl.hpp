#pragma once
// Internal: Winograd F(2x2, 3x3) and F(4x4, 3x3) for stride-1, dilation-1 3x3 Conv2d on Nc16hw,
// written once over the SIMD traits class `T` of conv_direct_impl.hpp (plus add / sub) and
// instantiated by each ISA file. No intrinsics here. No stability promise.
//
// Scheme (m = 2 or 4, alpha = m + 2, P = alpha^2 positions): the output is cut into m x m
// tiles, each read from an alpha x alpha input patch. A work item is a run of `tiles`
// consecutive tiles (row-major over the tile grid) of one image:
//   1. input transform  V[p][cbi][t][16] = (B^T d B)[p] per tile t, channel block, p < P;
//   2. P GEMMs          M[p][cbo][t][16] = V[p] (tiles x cin) * U[p] (cin x cout): exactly a
//      1x1 convolution over `tiles` pixels, run by the direct kernel's register-blocked tiles;
//   3. output transform y = A^T M A + bias, activation, stored for the valid pixels.
// U = G g G^T is precomputed at prepare time (double, rounded once) in the packed layout of a
// 1x1 conv per p: [P][cout/16][cin/16][16 ci][16 co]. Each thread owns one V and one M buffer
// (prepare-time workspace), so run() allocates nothing. Multiplies per output: 9 (direct),
// 4 (m = 2), 2.25 (m = 4). F(2x2) transforms use only 0, +-1, +-1/2 and keep the rounding
// error near the direct convolution's; F(4x4) (points 0, +-1, +-2) costs about 10x more
// rounding error (still ~1e-5 relative, the unit test bounds it) and is used on large maps only.
#include <algorithm>
#include <cstdint>

#include "henav/ssc/detail/conv_direct_impl.hpp"

#if defined(HENAV_HAVE_OPENMP)
#include <omp.h>
#endif

namespace henav::ssc::detail::conv_winograd {

inline constexpr int kB = kChannelBlock;

// Floats of workspace one thread needs for `tiles` tiles of F(m x m, 3x3).
inline std::int64_t thread_floats(int m, int cbi, int cbo, int tiles) noexcept {
  return std::int64_t{m + 2} * (m + 2) * (cbi + cbo) * tiles * kB;
}

// F(4x4, 3x3), 1-D: t = B^T d (6 -> 6) and y = A^T m (6 -> 4).
template <class T>
inline void bt6(const typename T::V* d, typename T::V* t) noexcept {
  using V = typename T::V;
  const V four = T::set1(4.0f), mfour = T::set1(-4.0f), two = T::set1(2.0f);
  t[0] = T::fma(four, T::sub(d[0], d[2]), T::sub(d[4], d[2]));
  const V a = T::fma(mfour, d[2], d[4]), b = T::fma(mfour, d[1], d[3]);
  t[1] = T::add(a, b);
  t[2] = T::sub(a, b);
  const V c = T::sub(d[4], d[2]), e = T::mul(two, T::sub(d[3], d[1]));
  t[3] = T::add(c, e);
  t[4] = T::sub(c, e);
  t[5] = T::fma(four, T::sub(d[1], d[3]), T::sub(d[5], d[3]));
}
template <class T>
inline void at6(const typename T::V* m, typename T::V* y) noexcept {
  using V = typename T::V;
  const V a = T::add(m[1], m[2]), b = T::sub(m[1], m[2]), c = T::add(m[3], m[4]), d = T::sub(m[3], m[4]);
  y[0] = T::add(T::add(m[0], a), c);
  y[1] = T::fma(T::set1(2.0f), d, b);
  y[2] = T::fma(T::set1(4.0f), c, a);
  y[3] = T::add(T::fma(T::set1(8.0f), d, b), m[5]);
}

template <class T>
void input_transform4(const float* in_c, int H, int W, int y0, int x0, float* dst, std::int64_t pstride) noexcept {
  using V = typename T::V;
  constexpr int kVpb = T::kVecsPerBlock;
  const bool inside = y0 >= 0 && x0 >= 0 && y0 + 6 <= H && x0 + 6 <= W;
  HENAV_CONV_UNROLL
  for (int v = 0; v < kVpb; ++v) {
    V t[6][6];  // t[r] = B^T applied along x to input row r
    const V z = T::set1(0.0f);
    HENAV_CONV_UNROLL
    for (int r = 0; r < 6; ++r) {
      V d[6];
      const int y = y0 + r;
      if (inside) {
        HENAV_CONV_UNROLL
        for (int c = 0; c < 6; ++c) d[c] = T::load(in_c + (std::int64_t{y} * W + x0 + c) * kB + v * T::kLanes);
      } else {
        for (int c = 0; c < 6; ++c) {
          const int x = x0 + c;
          d[c] = (y >= 0 && y < H && x >= 0 && x < W) ? T::load(in_c + (std::int64_t{y} * W + x) * kB + v * T::kLanes)
                                                      : z;
        }
      }
      bt6<T>(d, t[r]);
    }
    HENAV_CONV_UNROLL
    for (int c = 0; c < 6; ++c) {  // B^T along y
      V col[6], o[6];
      HENAV_CONV_UNROLL
      for (int r = 0; r < 6; ++r) col[r] = t[r][c];
      bt6<T>(col, o);
      HENAV_CONV_UNROLL
      for (int r = 0; r < 6; ++r) T::store(dst + std::int64_t{r * 6 + c} * pstride + v * T::kLanes, o[r]);
    }
  }
}

template <class T>
void output_transform4(const float* src, std::int64_t pstride, const float* bias, ActivationKind act, float slope,
                       float* out_c, int OH, int OW, int oy, int ox) noexcept {
  using V = typename T::V;
  constexpr int kVpb = T::kVecsPerBlock;
  const int ny = std::min(4, OH - oy), nx = std::min(4, OW - ox);
  HENAV_CONV_UNROLL
  for (int v = 0; v < kVpb; ++v) {
    V s[4][6];  // A^T along y, per column
    HENAV_CONV_UNROLL
    for (int c = 0; c < 6; ++c) {
      V col[6], o[4];
      HENAV_CONV_UNROLL
      for (int r = 0; r < 6; ++r) col[r] = T::load(src + std::int64_t{r * 6 + c} * pstride + v * T::kLanes);
      at6<T>(col, o);
      HENAV_CONV_UNROLL
      for (int r = 0; r < 4; ++r) s[r][c] = o[r];
    }
    const V b = T::load(bias + v * T::kLanes);
    const V sl = T::set1(slope);
    HENAV_CONV_UNROLL
    for (int r = 0; r < 4; ++r) {
      V y[4];
      at6<T>(s[r], y);
      HENAV_CONV_UNROLL
      for (int c = 0; c < 4; ++c) {
        y[c] = T::add(y[c], b);
        if (act == ActivationKind::Relu) y[c] = T::relu(y[c]);
        else if (act == ActivationKind::LeakyRelu) y[c] = T::leaky(y[c], sl);
      }
      if (r < ny) {
        if (nx == 4) {
          HENAV_CONV_UNROLL
          for (int c = 0; c < 4; ++c) T::store(out_c + (std::int64_t{oy + r} * OW + ox + c) * kB + v * T::kLanes, y[c]);
        } else {
          for (int c = 0; c < nx; ++c) T::store(out_c + (std::int64_t{oy + r} * OW + ox + c) * kB + v * T::kLanes, y[c]);
        }
      }
    }
  }
}

template <class T>
void input_transform(const float* in_c, int H, int W, int y0, int x0, float* dst, std::int64_t pstride) noexcept {
  using V = typename T::V;
  constexpr int kVpb = T::kVecsPerBlock;
  const bool inside = y0 >= 0 && x0 >= 0 && y0 + 4 <= H && x0 + 4 <= W;
  HENAV_CONV_UNROLL
  for (int v = 0; v < kVpb; ++v) {
    V d[4][4];
    if (inside) {
      HENAV_CONV_UNROLL
      for (int r = 0; r < 4; ++r)
        HENAV_CONV_UNROLL
        for (int c = 0; c < 4; ++c)
          d[r][c] = T::load(in_c + (std::int64_t{y0 + r} * W + x0 + c) * kB + v * T::kLanes);
    } else {
      const V z = T::set1(0.0f);
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) {
          const int y = y0 + r, x = x0 + c;
          d[r][c] = (y >= 0 && y < H && x >= 0 && x < W)
                        ? T::load(in_c + (std::int64_t{y} * W + x) * kB + v * T::kLanes)
                        : z;
        }
    }
    V t[4][4];
    HENAV_CONV_UNROLL
    for (int c = 0; c < 4; ++c) {  // B^T d: rows
      t[0][c] = T::sub(d[0][c], d[2][c]);
      t[1][c] = T::add(d[1][c], d[2][c]);
      t[2][c] = T::sub(d[2][c], d[1][c]);
      t[3][c] = T::sub(d[1][c], d[3][c]);
    }
    HENAV_CONV_UNROLL
    for (int r = 0; r < 4; ++r) {  // (B^T d) B: columns
      float* o = dst + std::int64_t{r * 4} * pstride + v * T::kLanes;
      T::store(o, T::sub(t[r][0], t[r][2]));
      T::store(o + pstride, T::add(t[r][1], t[r][2]));
      T::store(o + 2 * pstride, T::sub(t[r][2], t[r][1]));
      T::store(o + 3 * pstride, T::sub(t[r][1], t[r][3]));
    }
  }
}

template <class T>
void output_transform(const float* src, std::int64_t pstride, const float* bias, ActivationKind act, float slope,
                      float* out_c, int OH, int OW, int oy, int ox) noexcept {
  using V = typename T::V;
  constexpr int kVpb = T::kVecsPerBlock;
  const int ny = std::min(2, OH - oy), nx = std::min(2, OW - ox);
  HENAV_CONV_UNROLL
  for (int v = 0; v < kVpb; ++v) {
    V m[4][4];
    HENAV_CONV_UNROLL
    for (int r = 0; r < 4; ++r)
      HENAV_CONV_UNROLL
      for (int c = 0; c < 4; ++c) m[r][c] = T::load(src + std::int64_t{r * 4 + c} * pstride + v * T::kLanes);
    V s[2][4];
    HENAV_CONV_UNROLL
    for (int c = 0; c < 4; ++c) {  // A^T m
      s[0][c] = T::add(T::add(m[0][c], m[1][c]), m[2][c]);
      s[1][c] = T::sub(T::sub(m[1][c], m[2][c]), m[3][c]);
    }
    const V b = T::load(bias + v * T::kLanes);
    V y[2][2];
    HENAV_CONV_UNROLL
    for (int r = 0; r < 2; ++r) {  // (A^T m) A + bias
      y[r][0] = T::add(T::add(T::add(s[r][0], s[r][1]), s[r][2]), b);
      y[r][1] = T::add(T::sub(T::sub(s[r][1], s[r][2]), s[r][3]), b);
    }
    if (act == ActivationKind::Relu) {
      HENAV_CONV_UNROLL
      for (int r = 0; r < 2; ++r)
        HENAV_CONV_UNROLL
        for (int c = 0; c < 2; ++c) y[r][c] = T::relu(y[r][c]);
    } else if (act == ActivationKind::LeakyRelu) {
      const V sl = T::set1(slope);
      HENAV_CONV_UNROLL
      for (int r = 0; r < 2; ++r)
        HENAV_CONV_UNROLL
        for (int c = 0; c < 2; ++c) y[r][c] = T::leaky(y[r][c], sl);
    }
    for (int r = 0; r < ny; ++r)
      for (int c = 0; c < nx; ++c)
        T::store(out_c + (std::int64_t{oy + r} * OW + ox + c) * kB + v * T::kLanes, y[r][c]);
  }
}

// p.winograd: U; p.workspace: threads * thread_floats(M, cbi, cbo, p.winograd_tiles) floats.
template <class T, int M>
void run(const ConvProblem& p, const TensorView& in, const TensorView& out, int threads) noexcept {
  static_assert(M == 2 || M == 4, "F(2x2, 3x3) or F(4x4, 3x3)");
  constexpr int kPos = (M + 2) * (M + 2);
  const Shape is = in.shape(), os = out.shape();
  const int cbi = in.channel_blocks(), cbo = out.channel_blocks();
  const int th = (os.h + M - 1) / M, tw = (os.w + M - 1) / M;
  const std::int64_t per_image = std::int64_t{th} * tw;
  const int tiles = p.winograd_tiles;
  const std::int64_t chunks = (per_image + tiles - 1) / tiles;
  const int osplit = std::max(1, p.winograd_osplit);
  const std::int64_t items = chunks * is.n * osplit;
  const std::int64_t vp = std::int64_t{cbi} * tiles * kB;  // floats between positions in V
  const std::int64_t mp = std::int64_t{cbo} * tiles * kB;  // ... in M
  const std::int64_t ws = thread_floats(M, cbi, cbo, tiles);
  constexpr int kMaxOb = T::kMaxOb;
  const int groups = (cbo + kMaxOb - 1) / kMaxOb;
  const std::int64_t per_icb = std::int64_t{kB} * kB * kMaxOb * static_cast<std::int64_t>(sizeof(float));
  const int icb_chunk = static_cast<int>(std::max<std::int64_t>(1, (256 * 1024) / per_icb));

  auto work = [&](std::int64_t item, float* wsp) {
    // item = (image, tile run, output share); the shares of one run are adjacent items
    const int share = static_cast<int>(item % osplit);
    const std::int64_t it = item / osplit;
    const int g0 = static_cast<int>(std::int64_t{groups} * share / osplit);
    const int g1 = static_cast<int>(std::int64_t{groups} * (share + 1) / osplit);
    const int n = static_cast<int>(it / chunks);
    const std::int64_t t0 = (it % chunks) * tiles;
    const int nt = static_cast<int>(std::min<std::int64_t>(tiles, per_image - t0));
    float* Vb = wsp;
    float* Mb = wsp + kPos * vp;
    // 1. input transform
    for (int cb = 0; cb < cbi; ++cb) {
      const float* in_c = in.data() + n * in.nstride() + cb * in.cstride();
      for (int t = 0; t < nt; ++t) {
        const std::int64_t ti = t0 + t;
        const int ty = static_cast<int>(ti / tw), tx = static_cast<int>(ti % tw);
        float* dst = Vb + (std::int64_t{cb} * tiles + t) * kB;
        if constexpr (M == 2)
          input_transform<T>(in_c, is.h, is.w, M * ty - p.ph, M * tx - p.pw, dst, vp);
        else
          input_transform4<T>(in_c, is.h, is.w, M * ty - p.ph, M * tx - p.pw, dst, vp);
      }
    }
    // 2. per position, a 1x1 conv over the nt tiles
    conv_direct::Geometry g{};
    g.in_cs = std::int64_t{tiles} * kB;
    g.out_cs = std::int64_t{tiles} * kB;
    g.in_ns = g.out_ns = 0;
    g.D = g.OD = g.H = g.OH = 1;
    g.W = g.OW = nt;
    g.cbi = cbi;
    g.cbo = cbo;
    g.kd = g.kh = g.kw = 1;
    g.pd = g.ph = g.pw = 0;
    g.dd = g.dh = g.dw = 1;
    g.w_ob = std::int64_t{cbi} * kB * kB;
    g.bias = p.winograd_zero_bias;
    g.act = ActivationKind::None;
    g.slope = 0.0f;
    for (int pos = 0; pos < kPos; ++pos) {
      g.in = Vb + pos * vp;
      g.out = Mb + pos * mp;
      g.w = p.winograd + std::int64_t{pos} * cbo * cbi * kB * kB;
      for (int grp = g0; grp < g1; ++grp) {
        const int ob0 = grp * kMaxOb;
        conv_direct::gemm_row<T>(g, 0, ob0, std::min(kMaxOb, cbo - ob0), 0, nt, icb_chunk);
      }
    }
    // 3. output transform
    for (int cb = g0 * kMaxOb; cb < std::min(cbo, g1 * kMaxOb); ++cb) {
      float* out_c = out.data() + n * out.nstride() + cb * out.cstride();
      const float* bias = p.packed_bias + cb * kB;
      for (int t = 0; t < nt; ++t) {
        const std::int64_t ti = t0 + t;
        const int ty = static_cast<int>(ti / tw), tx = static_cast<int>(ti % tw);
        const float* src = Mb + (std::int64_t{cb} * tiles + t) * kB;
        if constexpr (M == 2)
          output_transform<T>(src, mp, bias, p.act.kind, p.act.slope, out_c, os.h, os.w, M * ty, M * tx);
        else
          output_transform4<T>(src, mp, bias, p.act.kind, p.act.slope, out_c, os.h, os.w, M * ty, M * tx);
      }
    }
  };
#if defined(HENAV_HAVE_OPENMP)
  const int nthr = static_cast<int>(std::min<std::int64_t>(threads, items));
#pragma omp parallel num_threads(nthr) if (nthr > 1)
  {
    float* wsp = p.workspace + omp_get_thread_num() * ws;
#pragma omp for schedule(static)
    for (std::int64_t it = 0; it < items; ++it) work(it, wsp);
  }
#else
  (void)threads;
  for (std::int64_t it = 0; it < items; ++it) work(it, p.workspace);
#endif
}

}  // namespace henav::ssc::detail::conv_winograd
