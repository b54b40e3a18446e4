#include "test_seed.hpp"
#include <gtest/gtest.h>

#include <algorithm>
#include <tuple>
#include <cmath>
#include <cstdlib>
#include <random>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/subm_conv3d.hpp"

using namespace henav::ssc;

namespace {
unsigned test_seed() {
  return static_cast<unsigned>(henav_test::seed_from_env(20240611u));
}

std::shared_ptr<const CoordSet> random_set(std::mt19937& rng, const GridExtent& e, double occupancy) {
  std::vector<Coord> coords;
  std::bernoulli_distribution on(occupancy);
  for (int b = 0; b < e.batch; ++b)
    for (int x = 0; x < e.x; ++x)
      for (int y = 0; y < e.y; ++y)
        for (int z = 0; z < e.z; ++z)
          if (on(rng)) coords.push_back({b, x, y, z});
  // Always include grid corners so boundaries are exercised.
  for (const Coord c : {Coord{0, 0, 0, 0}, Coord{e.batch - 1, e.x - 1, e.y - 1, e.z - 1}, Coord{0, e.x - 1, 0, e.z - 1}})
    if (std::find(coords.begin(), coords.end(), c) == coords.end()) coords.push_back(c);
  std::shuffle(coords.begin(), coords.end(), rng);
  return CoordSet::create(e, coords);
}

std::vector<float> uniform(std::mt19937& rng, std::size_t n, float lo, float hi) {
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = d(rng);
  return v;
}

// The oracle: scatter to dense [B][C][X][Y][Z], plain dense cross-correlation with zero padding
// (kernel in KRSC with axes z, y, x), gather at the active sites.
std::vector<float> dense_oracle(const CoordSet& cs, const std::vector<float>& feat, int cin, int cout, int ks,
                                int dil, const std::vector<float>& w_krsc, const float* bias) {
  const GridExtent& e = cs.extent();
  const int X = e.x, Y = e.y, Z = e.z, h = ks / 2;
  const std::size_t sp = static_cast<std::size_t>(X) * Y * Z;
  std::vector<float> dense(static_cast<std::size_t>(e.batch) * cin * sp, 0.0f);
  for (std::int64_t r = 0; r < cs.size(); ++r) {
    const Coord c = cs.coord(r);
    for (int i = 0; i < cin; ++i)
      dense[(static_cast<std::size_t>(c.b) * cin + i) * sp + (static_cast<std::size_t>(c.x) * Y + c.y) * Z + c.z] =
          feat[static_cast<std::size_t>(r) * cin + i];
  }
  std::vector<float> conv(static_cast<std::size_t>(e.batch) * cout * sp, 0.0f);
  for (int b = 0; b < e.batch; ++b)
    for (int o = 0; o < cout; ++o)
      for (int x = 0; x < X; ++x)
        for (int y = 0; y < Y; ++y)
          for (int z = 0; z < Z; ++z) {
            double acc = bias ? bias[o] : 0.0;
            for (int kz = 0; kz < ks; ++kz)
              for (int ky = 0; ky < ks; ++ky)
                for (int kx = 0; kx < ks; ++kx) {
                  const int xx = x + (kx - h) * dil, yy = y + (ky - h) * dil, zz = z + (kz - h) * dil;
                  if (xx < 0 || xx >= X || yy < 0 || yy >= Y || zz < 0 || zz >= Z) continue;
                  const int k = (kz * ks + ky) * ks + kx;
                  for (int i = 0; i < cin; ++i)
                    acc += static_cast<double>(w_krsc[(static_cast<std::size_t>(o) * ks * ks * ks + k) * cin + i]) *
                           dense[(static_cast<std::size_t>(b) * cin + i) * sp + (static_cast<std::size_t>(xx) * Y + yy) * Z + zz];
                }
            conv[(static_cast<std::size_t>(b) * cout + o) * sp + (static_cast<std::size_t>(x) * Y + y) * Z + z] =
                static_cast<float>(acc);
          }
  std::vector<float> out(static_cast<std::size_t>(cs.size()) * cout);
  for (std::int64_t r = 0; r < cs.size(); ++r) {
    const Coord c = cs.coord(r);
    for (int o = 0; o < cout; ++o)
      out[static_cast<std::size_t>(r) * cout + o] =
          conv[(static_cast<std::size_t>(c.b) * cout + o) * sp + (static_cast<std::size_t>(c.x) * Y + c.y) * Z + c.z];
  }
  return out;
}

float act(float v, SubmActivation a, float slope) {
  if (a == SubmActivation::Relu) return v > 0 ? v : 0;
  if (a == SubmActivation::LeakyRelu) return v > 0 ? v : v * slope;
  return v;
}

std::vector<float> run_conv(const SubmConv3dParams& p, const std::vector<float>& w, const float* bias,
                            const std::shared_ptr<const CoordSet>& cs, const std::vector<float>& in,
                            const float* residual, int threads, bool reference,
                            RulebookAlgorithm algo = RulebookAlgorithm::SymmetricInputCentric) {
  SubmConv3d conv(p, w.data(), bias);
  Context ctx;
  ctx.threads = threads;
  ctx.force_reference = reference;
  RulebookCache cache(algo);
  conv.prepare(ctx, cache, cs);
  std::vector<float> out(static_cast<std::size_t>(cs->size()) * p.out_channels, -7.0f);
  conv.bind(in.data(), out.data(), residual);
  conv.run();
  return out;
}
}  // namespace

TEST(SubmConv3d, MatchesDenseReference) {
  const unsigned seed = test_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  const int channel_choices[] = {1, 3, 8, 16, 17, 31, 32, 48, 64};
  for (int trial = 0; trial < 24; ++trial) {
    std::uniform_int_distribution<int> dim(3, 11), ch(0, 8);
    const GridExtent e{1 + trial % 2, dim(rng), dim(rng), std::max(3, dim(rng) / 2)};
    const double occ = 0.01 + 0.09 * (trial % 7) / 6.0;
    const auto cs = random_set(rng, e, occ);
    SubmConv3dParams p;
    p.in_channels = channel_choices[ch(rng)];
    p.out_channels = channel_choices[ch(rng)];
    p.kernel_size = trial % 6 == 5 ? 5 : 3;
    p.dilation = trial % 8 == 7 ? 2 : 1;
    p.has_bias = trial % 2 == 0;
    p.activation = static_cast<SubmActivation>(trial % 3);
    const int kv = p.kernel_size * p.kernel_size * p.kernel_size;
    const float wscale = 1.0f / std::sqrt(static_cast<float>(p.in_channels * 9));
    const auto w = uniform(rng, static_cast<std::size_t>(p.out_channels) * kv * p.in_channels, -wscale, wscale);
    const auto bias = uniform(rng, static_cast<std::size_t>(p.out_channels), -0.5f, 0.5f);
    const auto in = uniform(rng, static_cast<std::size_t>(cs->size()) * p.in_channels, -1.0f, 1.0f);
    const bool with_res = trial % 4 == 1;
    const auto res = uniform(rng, static_cast<std::size_t>(cs->size()) * p.out_channels, -1.0f, 1.0f);
    auto expect = dense_oracle(*cs, in, p.in_channels, p.out_channels, p.kernel_size, p.dilation, w,
                               p.has_bias ? bias.data() : nullptr);
    for (std::size_t i = 0; i < expect.size(); ++i)
      expect[i] = act(expect[i] + (with_res ? res[i] : 0.0f), p.activation, p.negative_slope);
    const float* b = p.has_bias ? bias.data() : nullptr;
    const float* r = with_res ? res.data() : nullptr;
    SCOPED_TRACE("trial " + std::to_string(trial) + " rows " + std::to_string(cs->size()) + " cin " +
                 std::to_string(p.in_channels) + " cout " + std::to_string(p.out_channels) + " k " +
                 std::to_string(p.kernel_size) + " d " + std::to_string(p.dilation));
    for (int variant = 0; variant < 4; ++variant) {
      const auto got = run_conv(p, w, b, cs, in, r, variant == 2 ? 2 : 1, variant == 0,
                                variant == 3 ? RulebookAlgorithm::OutputCentric : RulebookAlgorithm::SymmetricInputCentric);
      ASSERT_EQ(got.size(), expect.size());
      float worst = 0;
      for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::fabs(got[i] - expect[i]));
      EXPECT_LE(worst, 1e-4f) << "variant " << variant;
    }
  }
}

TEST(SubmConv3d, Kernel1UsesSpconvTransposedLayout) {
  std::mt19937 rng(test_seed());
  const auto cs = random_set(rng, GridExtent{1, 5, 5, 5}, 0.3);
  const int cin = 5, cout = 3;
  const auto w = uniform(rng, static_cast<std::size_t>(cin) * cout, -1, 1);  // stored [C_out,1,1,1,C_in]
  const auto in = uniform(rng, static_cast<std::size_t>(cs->size()) * cin, -1, 1);
  SubmConv3dParams p;
  p.in_channels = cin;
  p.out_channels = cout;
  p.kernel_size = 1;
  for (bool quirk : {true, false}) {
    p.spconv_kernel1_quirk = quirk;
    for (bool reference : {true, false}) {
      const auto got = run_conv(p, w, nullptr, cs, in, nullptr, 1, reference);
      for (std::int64_t r = 0; r < cs->size(); ++r)
        for (int o = 0; o < cout; ++o) {
          float e = 0;
          for (int i = 0; i < cin; ++i)
            e += in[static_cast<std::size_t>(r * cin + i)] *
                 (quirk ? w[static_cast<std::size_t>(i * cout + o)] : w[static_cast<std::size_t>(o * cin + i)]);
          EXPECT_NEAR(got[static_cast<std::size_t>(r * cout + o)], e, 1e-5f);
        }
    }
  }
}

TEST(SubmConv3d, OneThreadIsBitReproducibleAcrossRulebookVariants) {
  std::mt19937 rng(test_seed());
  const auto cs = random_set(rng, GridExtent{1, 24, 24, 12}, 0.08);
  SubmConv3dParams p;
  p.in_channels = 32;
  p.out_channels = 32;
  p.activation = SubmActivation::LeakyRelu;
  const auto w = uniform(rng, 32u * 27u * 32u, -0.05f, 0.05f);
  const auto in = uniform(rng, static_cast<std::size_t>(cs->size()) * 32, -1, 1);
  const auto a = run_conv(p, w, nullptr, cs, in, nullptr, 1, false);
  const auto b = run_conv(p, w, nullptr, cs, in, nullptr, 1, false);
  const auto c = run_conv(p, w, nullptr, cs, in, nullptr, 1, false, RulebookAlgorithm::OutputCentric);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
  const auto t2 = run_conv(p, w, nullptr, cs, in, nullptr, 2, false);
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(a[i], t2[i], 1e-5f);
}

TEST(SubmConv3d, ValidationNamesTheField) {
  SubmConv3dParams p;
  EXPECT_NE(p.validate().message().find("in_channels"), std::string::npos);
  p.in_channels = 4;
  EXPECT_NE(p.validate().message().find("out_channels"), std::string::npos);
  p.out_channels = 4;
  p.kernel_size = 2;
  EXPECT_NE(p.validate().message().find("kernel_size"), std::string::npos);
  p.kernel_size = 3;
  p.dilation = 0;
  EXPECT_NE(p.validate().message().find("dilation"), std::string::npos);
  p.dilation = 1;
  EXPECT_TRUE(p.validate().is_ok());
  const std::vector<float> w(4 * 27 * 4, 0.0f), b(4, 0.0f);
  EXPECT_THROW(SubmConv3d(p, w.data(), b.data()), henav::Error);  // bias without has_bias
  p.has_bias = true;
  EXPECT_THROW(SubmConv3d(p, w.data(), nullptr), henav::Error);
  EXPECT_THROW(SubmConv3d(p, nullptr, b.data()), henav::Error);
  SubmConv3d conv(p, w.data(), b.data());
  Context ctx;
  ctx.threads = 0;
  RulebookCache cache;
  EXPECT_THROW(conv.prepare(ctx, cache, CoordSet::create(GridExtent{1, 2, 2, 2}, {})), henav::Error);
  ctx.threads = 1;
  conv.prepare(ctx, cache, CoordSet::create(GridExtent{1, 2, 2, 2}, {}));
  conv.bind(nullptr, nullptr);
  conv.run();  // zero rows: nothing to do
  EXPECT_EQ(conv.macs(), 0);
}

// The AVX-512 kernel is chosen for C_out % 16 == 0 on AVX-512 CPUs and agrees with the oracle.
TEST(SubmConv3d, Avx512KernelMatchesReference) {
  if (detect_isa() != Isa::Avx512) GTEST_SKIP() << "no AVX-512";
  const unsigned seed = test_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed + 7);
  for (const auto& io : {std::pair<int, int>{16, 16}, {32, 64}, {17, 48}, {128, 128}, {64, 80}}) {
    const GridExtent e{1, 20, 18, 9};
    const auto cs = random_set(rng, e, 0.08);
    SubmConv3dParams p;
    p.in_channels = io.first;
    p.out_channels = io.second;
    p.has_bias = true;
    p.activation = SubmActivation::LeakyRelu;
    const auto w = uniform(rng, static_cast<std::size_t>(27 * io.first * io.second), -0.2f, 0.2f);
    const auto b = uniform(rng, static_cast<std::size_t>(io.second), -0.1f, 0.1f);
    const auto x = uniform(rng, static_cast<std::size_t>(cs->size() * io.first), -1.0f, 1.0f);
    const auto res = uniform(rng, static_cast<std::size_t>(cs->size() * io.second), -1.0f, 1.0f);
    std::vector<float> want(res.size()), got(res.size());
    for (int variant = 0; variant < 3; ++variant) {
      Context ctx;
      ctx.force_reference = variant == 0;
      ctx.threads = variant == 2 ? 2 : 1;
      RulebookCache cache;
      SubmConv3d conv(p, w.data(), b.data());
      conv.prepare(ctx, cache, cs);
      EXPECT_STREQ(conv.variant(), variant == 0 ? "subm_conv3d_f32_ref" : "subm_conv3d_f32_avx512");
      conv.bind(x.data(), variant == 0 ? want.data() : got.data(), res.data());
      conv.run();
      if (variant == 0) continue;
      double err = 0;
      for (std::size_t i = 0; i < got.size(); ++i) err = std::max(err, static_cast<double>(std::fabs(got[i] - want[i])));
      EXPECT_LE(err, 1e-4) << io.first << " -> " << io.second << " threads " << ctx.threads;
    }
  }
}

// Rows in key order (as LBSCNet's coordinate sets are) give rulebooks whose outputs ascend per
// offset; the AVX-512 kernel then splits the outputs by row range with no barriers. Shuffled rows
// keep the per-offset split. Both equal the 1-thread result bit for bit (the offsets add in the
// same order per output) and match the oracle.
namespace {
void check_row_split(const GridExtent& e, unsigned seed_offset) {
  const unsigned seed = test_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed + seed_offset);
  const auto shuffled = random_set(rng, e, 0.1);
  std::vector<Coord> coords;
  for (std::int64_t r = 0; r < shuffled->size(); ++r) coords.push_back(shuffled->coord(r));
  std::sort(coords.begin(), coords.end(), [](const Coord& a, const Coord& b) {
    return std::tie(a.b, a.x, a.y, a.z) < std::tie(b.b, b.x, b.y, b.z);
  });
  const auto sorted = CoordSet::create(e, coords);
  SubmConv3dParams p;
  p.in_channels = 24;
  p.out_channels = 32;
  p.has_bias = true;
  p.activation = SubmActivation::LeakyRelu;
  const auto w = uniform(rng, static_cast<std::size_t>(27 * p.in_channels * p.out_channels), -0.2f, 0.2f);
  const auto b = uniform(rng, static_cast<std::size_t>(p.out_channels), -0.1f, 0.1f);
  const auto x = uniform(rng, static_cast<std::size_t>(sorted->size() * p.in_channels), -1.0f, 1.0f);
  for (const auto& cs : {sorted, shuffled}) {
    const bool is_sorted = cs == sorted;
    SCOPED_TRACE(is_sorted ? "sorted rows" : "shuffled rows");
    std::vector<float> want(static_cast<std::size_t>(cs->size() * p.out_channels)), one(want.size());
    for (int threads : {0, 1, 2, 3}) {  // 0: the oracle
      Context ctx;
      ctx.force_reference = threads == 0;
      ctx.threads = std::max(1, threads);
      RulebookCache cache;
      SubmConv3d conv(p, w.data(), b.data());
      conv.prepare(ctx, cache, cs);
      if (threads == 1) {
        EXPECT_EQ(conv.rulebook()->outputs_ascending(), is_sorted);
      }
      std::vector<float> got(want.size());
      conv.bind(x.data(), threads == 0 ? want.data() : threads == 1 ? one.data() : got.data());
      conv.run();
      if (threads < 2) continue;
      EXPECT_EQ(got, one) << "threads " << threads;
      double err = 0;
      for (std::size_t i = 0; i < got.size(); ++i) err = std::max(err, static_cast<double>(std::fabs(got[i] - want[i])));
      EXPECT_LE(err, 1e-4) << "threads " << threads;
    }
  }
}
}  // namespace

TEST(SubmConv3d, Avx512RowSplitOnSortedRows) {
  if (detect_isa() != Isa::Avx512) GTEST_SKIP() << "no AVX-512";
  check_row_split(GridExtent{2, 17, 14, 9}, 11);
}

// ~2900 rows: more than one L2 block of output rows (1024 at 32 channels) per thread, so the
// blocked schedule's block boundaries are crossed on 1, 2 and 3 threads.
TEST(SubmConv3d, Avx512RowBlocksOnManySortedRows) {
  if (detect_isa() != Isa::Avx512) GTEST_SKIP() << "no AVX-512";
  check_row_split(GridExtent{1, 48, 40, 15}, 12);
}
