#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/criss_cross_attention.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::DenseBuffer;

struct CcaCase {
  const char* name;
  int n, c, h, w;
  float wscale;  // projection weight range: larger gives peakier softmaxes
};

// clang-format off
const std::vector<CcaCase>& cca_cases() {
  static const std::vector<CcaCase> cases = {
    {"tiny_c1_1x1",      1,   1,   1,   1, 1.0f},
    {"c1_1x5",           1,   1,   1,   5, 1.0f},
    {"c3_5x1",           1,   3,   5,   1, 1.0f},
    {"c5_3x7",           1,   5,   3,   7, 1.0f},
    {"c16_9x13",         1,  16,   9,  13, 0.5f},
    {"c17_13x31",        1,  17,  13,  31, 0.5f},
    {"c20_6x33_peaky",   1,  20,   6,  33, 2.0f},
    {"c33_17x16",        1,  33,  17,  16, 0.3f},
    {"c8_40x3",          1,   8,  40,   3, 0.5f},
    {"batch2_c12_7x9",   2,  12,   7,   9, 0.5f},
    {"c64_16x16",        1,  64,  16,  16, 0.2f},
    // LBSCNet channel counts at their real or reduced resolution (lbscnet-spec 3)
    {"cca3_c256_32x32",  1, 256,  32,  32, 0.08f},
    {"fusion2_c512_32x32_small", 1, 512, 12, 20, 0.06f},
    {"fusion0_c128_24x24", 1, 128, 24,  24, 0.1f},
  };
  return cases;
}
// clang-format on

CrissCrossAttentionWeights random_weights(int c, float scale, float gamma, std::mt19937& rng) {
  using henav::ssc::testing::random_vector;
  const std::size_t cc = static_cast<std::size_t>(c) * c, n = static_cast<std::size_t>(c);
  CrissCrossAttentionWeights w;
  w.query_weight = random_vector(cc, rng, -scale, scale);
  w.key_weight = random_vector(cc, rng, -scale, scale);
  w.value_weight = random_vector(cc, rng, -scale, scale);
  w.query_bias = random_vector(n, rng, -0.2f, 0.2f);
  w.key_bias = random_vector(n, rng, -0.2f, 0.2f);
  w.value_bias = random_vector(n, rng, -0.2f, 0.2f);
  w.gamma = gamma;
  return w;
}

struct Variant {
  Isa isa;
  const char* expected;
};
std::vector<Variant> fused_variants() {
  std::vector<Variant> v;
  if (detect_isa() >= Isa::Avx512) v.push_back({Isa::Avx512, "cca_f32_avx512_fused"});
  if (detect_isa() >= Isa::Avx2) v.push_back({Isa::Avx2, "cca_f32_avx2_fused"});
  return v;
}

constexpr double kRelTol = 2e-4;  // max-abs of (y - x) relative to the scale of gamma * out
constexpr double kNmseTol = 1e-8;

class CcaShapes : public ::testing::TestWithParam<CcaCase> {};

TEST_P(CcaShapes, FusedMatchesReference) {
  const CcaCase c = GetParam();
  const std::uint32_t seed = henav::ssc::testing::test_seed();
  SCOPED_TRACE(::testing::Message() << "HENAV_TEST_SEED=" << seed << " case=" << c.name);
  std::mt19937 rng(seed);
  // gamma = 1 so the attention output is not hidden under the residual.
  CrissCrossAttention op = CrissCrossAttention::create({c.c}, random_weights(c.c, c.wscale, 1.0f, rng));
  const Shape s{c.n, c.c, 1, c.h, c.w};
  DenseBuffer x(Layout::Nchw, s), ref(Layout::Nchw, s);
  henav::ssc::testing::fill_random(x.view, rng);
  Context rctx;
  rctx.force_reference = true;
  op.prepare(rctx, x.view, ref.view);
  EXPECT_STREQ(op.variant(), "cca_f32_ref");
  op.run();
  // Compare y - x (the attention part) so the residual does not mask errors.
  DenseBuffer ref_att(Layout::Nchw, s);
  for (std::int64_t i = 0; i < s.numel(); ++i)
    ref_att.data[static_cast<std::size_t>(i)] = ref.data[static_cast<std::size_t>(i)] - x.data[static_cast<std::size_t>(i)];

  for (const Layout layout : {Layout::Nchw, Layout::Nc16hw}) {
    DenseBuffer xin(layout, s);
    reorder(x.view, xin.view);
    for (const Variant& v : fused_variants())
      for (int threads : {1, 2, 3}) {
        SCOPED_TRACE(::testing::Message() << "isa=" << to_string(v.isa) << " threads=" << threads
                                          << " layout=" << to_string(layout));
        DenseBuffer y(layout, s);
        henav::ssc::fill(y.view, std::numeric_limits<float>::quiet_NaN());
        if (is_blocked(layout)) henav::ssc::fill(y.view, 0.0f);
        Context ctx;
        ctx.max_isa = v.isa;
        ctx.threads = threads;
        op.prepare(ctx, xin.view, y.view);
        EXPECT_STREQ(op.variant(), v.expected);
        op.run();
        DenseBuffer att(Layout::Nchw, s);
        reorder(y.view, att.view);
        for (std::int64_t i = 0; i < s.numel(); ++i)
          att.data[static_cast<std::size_t>(i)] -= x.data[static_cast<std::size_t>(i)];
        const auto e = henav::ssc::testing::compare(ref_att.view, att.view);
        EXPECT_EQ(e.nonfinite, 0) << e.str();
        EXPECT_LE(e.max_abs, kRelTol * std::max(1.0, e.scale)) << e.str();
        EXPECT_LE(e.nmse, kNmseTol) << e.str();
        EXPECT_TRUE(henav::ssc::testing::padding_is_zero(y.view));
      }
  }
}

INSTANTIATE_TEST_SUITE_P(Table, CcaShapes, ::testing::ValuesIn(cca_cases()),
                         [](const ::testing::TestParamInfo<CcaCase>& i) { return std::string(i.param.name); });

// C = 1, H = 1, W = 2: no column partner (the centre is masked), the row holds both pixels.
// x = [1, 2], Wq = 1, Wk = 2, Wv = 3, no biases, gamma = 0.5:
//   q = [1, 2], k = [2, 4], v = [3, 6]
//   pixel 0: energies (row) q0*k = [2, 4] -> A = softmax = [1, e^2] / (1 + e^2)
//            out = (3 + 6 e^2) / (1 + e^2);  y = 0.5 * out + 1
//   pixel 1: energies q1*k = [4, 8] -> A = [1, e^4] / (1 + e^4); y = 0.5 (3 + 6 e^4)/(1 + e^4) + 2
// and a 2x1 column case checks the diagonal mask: the pixel sees its column partner once and
// itself once (through the row).
TEST(CrissCrossAttention, HandComputedTiny) {
  CrissCrossAttentionWeights w;
  w.query_weight = {1.0f};
  w.key_weight = {2.0f};
  w.value_weight = {3.0f};
  w.gamma = 0.5f;
  CrissCrossAttention op = CrissCrossAttention::create({1}, w);
  const double e2 = std::exp(2.0), e4 = std::exp(4.0);
  const double row_expect[2] = {0.5 * (3 + 6 * e2) / (1 + e2) + 1, 0.5 * (3 + 6 * e4) / (1 + e4) + 2};
  // column: x = [1; 2] (H = 2, W = 1). Pixel 0: column partner h'=1 (energy q0*k1 = 4) and the
  // row centre (energy q0*k0 = 2): same numbers as above; pixel 1: partner h'=0 (q1*k0 = 4) and
  // centre (q1*k1 = 8): out = (3 e^4 + 6 e^8) / (e^4 + e^8).
  const double e8 = std::exp(8.0);
  const double col_expect[2] = {0.5 * (3 * e2 + 6 * e4) / (e2 + e4) + 1, 0.5 * (3 * e4 + 6 * e8) / (e4 + e8) + 2};
  for (int orient = 0; orient < 2; ++orient) {
    const Shape s = orient == 0 ? Shape{1, 1, 1, 1, 2} : Shape{1, 1, 1, 2, 1};
    const double* expect = orient == 0 ? row_expect : col_expect;
    std::vector<Context> ctxs(1);
    ctxs[0].force_reference = true;
    for (const Variant& v : fused_variants()) {
      Context c;
      c.max_isa = v.isa;
      ctxs.push_back(c);
    }
    for (const Context& ctx : ctxs)
      for (const Layout layout : {Layout::Nchw, Layout::Nc16hw}) {
        DenseBuffer x(layout, s), y(layout, s);
        x.view.at(0, 0, 0, 0, 0) = 1.0f;
        x.view.at(0, 0, 0, orient == 0 ? 0 : 1, orient == 0 ? 1 : 0) = 2.0f;
        op.prepare(ctx, x.view, y.view);
        op.run();
        for (int i = 0; i < 2; ++i) {
          const float got = y.view.at(0, 0, 0, orient == 0 ? 0 : i, orient == 0 ? i : 0);
          EXPECT_NEAR(got, expect[i], 1e-5) << op.variant() << " orient=" << orient << " i=" << i;
        }
      }
  }
}

TEST(CrissCrossAttention, LargeEnergiesStayFinite) {
  // Unscaled energies of several hundred: the softmax must subtract the max.
  std::mt19937 rng(henav::ssc::testing::test_seed());
  const int c = 64;
  CrissCrossAttention op = CrissCrossAttention::create({c}, random_weights(c, 1.5f, 1.0f, rng));
  const Shape s{1, c, 1, 8, 11};
  DenseBuffer x(Layout::Nchw, s), ref(Layout::Nchw, s), y(Layout::Nchw, s);
  henav::ssc::testing::fill_random(x.view, rng, -2.0f, 2.0f);
  Context rctx;
  rctx.force_reference = true;
  op.prepare(rctx, x.view, ref.view);
  op.run();
  op.prepare(Context{}, x.view, y.view);
  op.run();
  const auto e = henav::ssc::testing::compare(ref.view, y.view);
  EXPECT_EQ(e.nonfinite, 0) << e.str();
  EXPECT_LE(e.max_abs, 1e-3 * std::max(1.0, e.scale)) << e.str();
}

TEST(CrissCrossAttention, InPlaceAndGammaZero) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  const int c = 20;
  const Shape s{1, c, 1, 9, 10};
  for (const float gamma : {0.0f, 0.7f}) {
    CrissCrossAttention op = CrissCrossAttention::create({c}, random_weights(c, 0.3f, gamma, rng));
    DenseBuffer x(Layout::Nc16hw, s), ref(Layout::Nc16hw, s);
    henav::ssc::testing::fill_random(x.view, rng);
    op.prepare(Context{}, x.view, ref.view);
    op.run();
    if (gamma == 0.0f) {
      const auto e0 = henav::ssc::testing::compare(x.view, ref.view);
      EXPECT_EQ(e0.max_abs, 0.0) << e0.str();
    }
    op.prepare(Context{}, x.view, x.view);  // in place
    op.run();
    const auto e = henav::ssc::testing::compare(ref.view, x.view);
    EXPECT_EQ(e.max_abs, 0.0) << e.str();
  }
}

TEST(CrissCrossAttention, RejectsBadParamsAndTensors) {
  CrissCrossAttentionParams p;
  EXPECT_NE(p.validate().message().find("channels"), std::string::npos);
  p.channels = 4;
  EXPECT_TRUE(p.validate().is_ok());
  std::mt19937 rng(1);
  CrissCrossAttentionWeights w = random_weights(4, 1.0f, 0.0f, rng);
  {
    auto bad = w;
    bad.key_weight.pop_back();
    try {
      CrissCrossAttention::create(p, bad);
      FAIL() << "no throw";
    } catch (const henav::Error& e) {
      EXPECT_NE(std::string(e.what()).find("key_weight"), std::string::npos) << e.what();
    }
    bad = w;
    bad.value_bias.resize(3);
    EXPECT_THROW(CrissCrossAttention::create(p, bad), henav::Error);
    bad = w;
    bad.gamma = std::numeric_limits<float>::infinity();
    EXPECT_THROW(CrissCrossAttention::create(p, bad), henav::Error);
    bad = w;
    bad.query_bias.clear();  // empty bias means zero
    EXPECT_NO_THROW(CrissCrossAttention::create(p, bad));
  }
  CrissCrossAttention op = CrissCrossAttention::create(p, w);
  DenseBuffer x(Layout::Nc16hw, {1, 4, 1, 5, 6}), y(Layout::Nc16hw, {1, 4, 1, 5, 7});
  try {
    op.prepare(Context{}, x.view, y.view);
    FAIL() << "no throw";
  } catch (const henav::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("output"), std::string::npos) << m;
    EXPECT_NE(m.find("[1, 4, 1, 5, 7]"), std::string::npos) << m;
  }
  DenseBuffer wrong_c(Layout::Nc16hw, {1, 5, 1, 5, 6}), plain(Layout::Nchw, {1, 4, 1, 5, 6}),
      vol(Layout::Nc16dhw, {1, 4, 2, 5, 6}), good(Layout::Nc16hw, {1, 4, 1, 5, 6});
  EXPECT_THROW(op.prepare(Context{}, wrong_c.view, wrong_c.view), henav::Error);
  EXPECT_THROW(op.prepare(Context{}, x.view, plain.view), henav::Error);
  EXPECT_THROW(op.prepare(Context{}, vol.view, vol.view), henav::Error);
  Context bad_ctx;
  bad_ctx.threads = 0;
  EXPECT_THROW(op.prepare(bad_ctx, x.view, good.view), henav::Error);
}

}  // namespace
