#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/conv2d.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::Conv2dCase;
using henav::ssc::testing::DenseBuffer;

// Every optimised variant this CPU can run, plus the reference on the blocked layout.
struct Variant {
  Isa isa;
  const char* expected;
};
std::vector<Variant> blocked_variants(bool include_ref) {
  std::vector<Variant> v;
  if (detect_isa() >= Isa::Avx512) v.push_back({Isa::Avx512, "conv_f32_avx512_direct"});
  if (detect_isa() >= Isa::Avx2) v.push_back({Isa::Avx2, "conv_f32_avx2_direct"});
  if (include_ref) v.push_back({Isa::Scalar, "conv_f32_ref"});
  return v;
}

constexpr double kRelTol = 1e-4;  // max-abs relative to the output scale
constexpr double kNmseTol = 1e-9;

class Conv2dShapes : public ::testing::TestWithParam<Conv2dCase> {};

TEST_P(Conv2dShapes, VariantsMatchReference) {
  const Conv2dCase c = GetParam();
  const std::uint32_t seed = henav::ssc::testing::test_seed();
  SCOPED_TRACE(::testing::Message() << "HENAV_TEST_SEED=" << seed << " case=" << c.name);
  std::mt19937 rng(seed);
  const int k = c.kernel;
  const float wscale = 1.0f / std::sqrt(static_cast<float>(c.cin * k * k));
  const auto acts = {Activation::none(), Activation::relu(), Activation::leaky_relu(0.01f)};
  int act_i = 0;
  for (const Activation act : acts) {
    SCOPED_TRACE(::testing::Message() << "activation=" << to_string(act.kind));
    // The big real-shape cases only run with one activation to keep the suite fast.
    if (c.cin * c.cout * c.h * c.w > 20'000'000 && act_i++ > 0) break;
    Conv2dParams p;
    p.in_channels = c.cin;
    p.out_channels = c.cout;
    p.kernel = k;
    p.padding = c.padding;
    p.dilation = c.dilation;
    p.activation = act;
    p.algorithm = ConvAlgorithm::Direct;  // Winograd: Conv2dWinograd.MatchesReference
    auto w = henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout) * c.cin * k * k, rng,
                                               -wscale, wscale);
    auto b = henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout), rng);
    Conv2d conv = Conv2d::create(p, w, b);
    const Shape is{1, c.cin, 1, c.h, c.w};
    const Shape os = conv.output_shape(is);

    DenseBuffer in(Layout::Nchw, is), ref(Layout::Nchw, os);
    henav::ssc::testing::fill_random(in.view, rng);
    Context rctx;
    rctx.force_reference = true;
    conv.prepare(rctx, in.view, ref.view);
    EXPECT_STREQ(conv.variant(), "conv_f32_ref");
    conv.run();

    DenseBuffer bin(Layout::Nc16hw, is);
    reorder(in.view, bin.view);
    const bool small = std::int64_t{c.cin} * c.cout * c.h * c.w * k * k < 3'000'000;
    for (const Variant& v : blocked_variants(small)) {
      for (int threads : {1, 2}) {
        SCOPED_TRACE(::testing::Message() << "isa=" << to_string(v.isa) << " threads=" << threads);
        DenseBuffer bout(Layout::Nc16hw, os);
        henav::ssc::fill(bout.view, std::numeric_limits<float>::quiet_NaN());
        Context ctx;
        ctx.max_isa = v.isa;
        ctx.threads = threads;
        conv.prepare(ctx, bin.view, bout.view);
        EXPECT_STREQ(conv.variant(), v.expected);
        conv.run();
        const auto e = henav::ssc::testing::compare(ref.view, bout.view);
        EXPECT_EQ(e.nonfinite, 0) << e.str();
        EXPECT_LE(e.max_abs, kRelTol * std::max(1.0, e.scale)) << e.str();
        EXPECT_LE(e.nmse, kNmseTol) << e.str();
        EXPECT_TRUE(henav::ssc::testing::padding_is_zero(bout.view));
        if (v.isa == Isa::Scalar) break;  // the reference ignores threads
      }
    }
  }
}

std::vector<Conv2dCase> unit_cases() {
  std::vector<Conv2dCase> out;
  for (const auto& c : henav::ssc::testing::conv2d_cases())
    if (!c.large) out.push_back(c);
  return out;
}

INSTANTIATE_TEST_SUITE_P(Table, Conv2dShapes, ::testing::ValuesIn(unit_cases()),
                         [](const ::testing::TestParamInfo<Conv2dCase>& i) { return std::string(i.param.name); });

TEST(Conv2d, HandComputed3x3) {
  // in = 1..9 (3x3), all-ones kernel, bias 0.5, pad 1: each output is the sum of its 3x3
  // neighbourhood plus 0.5.
  const float expect[9] = {12.5f, 21.5f, 16.5f, 27.5f, 45.5f, 33.5f, 24.5f, 39.5f, 28.5f};
  Conv2dParams p;
  p.in_channels = 1;
  p.out_channels = 1;
  Conv2d conv = Conv2d::create(p, std::vector<float>(9, 1.0f), {0.5f});
  DenseBuffer in(Layout::Nchw, {1, 1, 1, 3, 3}), out(Layout::Nchw, {1, 1, 1, 3, 3});
  for (int i = 0; i < 9; ++i) in.data[static_cast<std::size_t>(i)] = static_cast<float>(i + 1);
  conv.prepare(Context{}, in.view, out.view);
  conv.run();
  for (int i = 0; i < 9; ++i) EXPECT_FLOAT_EQ(out.data[static_cast<std::size_t>(i)], expect[i]) << i;
  DenseBuffer bin(Layout::Nc16hw, {1, 1, 1, 3, 3}), bout(Layout::Nc16hw, {1, 1, 1, 3, 3});
  reorder(in.view, bin.view);
  for (const Variant& v : blocked_variants(true)) {
    Context ctx;
    ctx.max_isa = v.isa;
    conv.prepare(ctx, bin.view, bout.view);
    conv.run();
    for (int i = 0; i < 9; ++i)
      EXPECT_FLOAT_EQ(bout.view.at(0, 0, 0, i / 3, i % 3), expect[i]) << to_string(v.isa) << " " << i;
  }
}

TEST(Conv2d, FoldedBatchNormMatchesExplicit) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  Conv2dParams p;
  p.in_channels = 5;
  p.out_channels = 18;
  p.activation = Activation::leaky_relu(0.01f);
  auto w = henav::ssc::testing::random_vector(18 * 5 * 9, rng);
  auto b = henav::ssc::testing::random_vector(18, rng);
  BatchNormParams bn;
  bn.gamma = henav::ssc::testing::random_vector(18, rng, 0.5f, 1.5f);
  bn.beta = henav::ssc::testing::random_vector(18, rng);
  bn.mean = henav::ssc::testing::random_vector(18, rng);
  bn.var = henav::ssc::testing::random_vector(18, rng, 0.1f, 2.0f);
  Conv2d folded = Conv2d::create(p, w, b, &bn);
  Conv2dParams plain_p = p;
  plain_p.activation = Activation::none();
  Conv2d plain = Conv2d::create(plain_p, w, b);
  const Shape s{1, 5, 1, 6, 7};
  DenseBuffer in(Layout::Nchw, s), a(Layout::Nchw, {1, 18, 1, 6, 7}), r(Layout::Nchw, {1, 18, 1, 6, 7});
  henav::ssc::testing::fill_random(in.view, rng);
  folded.prepare(Context{}, in.view, a.view);
  folded.run();
  plain.prepare(Context{}, in.view, r.view);
  plain.run();
  for (int c = 0; c < 18; ++c)
    for (int y = 0; y < 6; ++y)
      for (int x = 0; x < 7; ++x) {
        const float v = (r.view.at(0, c, 0, y, x) - bn.mean[static_cast<std::size_t>(c)]) /
                            std::sqrt(bn.var[static_cast<std::size_t>(c)] + bn.eps) *
                            bn.gamma[static_cast<std::size_t>(c)] + bn.beta[static_cast<std::size_t>(c)];
        EXPECT_NEAR(a.view.at(0, c, 0, y, x), v > 0 ? v : 0.01f * v, 1e-5f);
      }
}

TEST(Conv2d, RejectsBadParams) {
  auto msg = [](const Conv2dParams& p) { return p.validate().message(); };
  Conv2dParams p;
  p.in_channels = 4;
  p.out_channels = 4;
  EXPECT_TRUE(p.validate().is_ok());
  Conv2dParams q = p;
  q.in_channels = 0;
  EXPECT_NE(msg(q).find("in_channels"), std::string::npos);
  q = p;
  q.out_channels = -1;
  EXPECT_NE(msg(q).find("out_channels"), std::string::npos);
  q = p;
  q.kernel = 2;
  EXPECT_NE(msg(q).find("kernel"), std::string::npos);
  q = p;
  q.padding = 3;
  EXPECT_NE(msg(q).find("padding"), std::string::npos);
  q = p;
  q.dilation = 0;
  EXPECT_NE(msg(q).find("dilation"), std::string::npos);
  q = p;
  q.activation = Activation::sigmoid();
  EXPECT_NE(msg(q).find("activation"), std::string::npos);
  q = p;
  q.activation = Activation::leaky_relu(-1.0f);
  EXPECT_NE(msg(q).find("slope"), std::string::npos);
  EXPECT_THROW(Conv2d::create(q, std::vector<float>(144), {}), henav::Error);
  EXPECT_THROW(Conv2d::create(p, std::vector<float>(143), {}), henav::Error);
  EXPECT_THROW(Conv2d::create(p, std::vector<float>(144), std::vector<float>(3)), henav::Error);
}

TEST(Conv2d, PrepareRejectsMismatchedTensors) {
  Conv2dParams p;
  p.in_channels = 4;
  p.out_channels = 8;
  Conv2d conv = Conv2d::create(p, std::vector<float>(8 * 4 * 9), {});
  DenseBuffer in(Layout::Nc16hw, {1, 4, 1, 5, 5}), out(Layout::Nc16hw, {1, 8, 1, 5, 6});
  try {
    conv.prepare(Context{}, in.view, out.view);
    FAIL() << "no throw";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), henav::ErrorCode::InvalidArgument);
    const std::string m = e.what();
    EXPECT_NE(m.find("output"), std::string::npos) << m;
    EXPECT_NE(m.find("[1, 8, 1, 5, 6]"), std::string::npos) << m;
    EXPECT_NE(m.find("[1, 8, 1, 5, 5]"), std::string::npos) << m;
  }
  DenseBuffer wrong_c(Layout::Nc16hw, {1, 5, 1, 5, 5}), good(Layout::Nc16hw, {1, 8, 1, 5, 5});
  EXPECT_THROW(conv.prepare(Context{}, wrong_c.view, good.view), henav::Error);
  DenseBuffer plain(Layout::Nchw, {1, 8, 1, 5, 5});
  EXPECT_THROW(conv.prepare(Context{}, in.view, plain.view), henav::Error);  // layouts differ
  DenseBuffer vol(Layout::Nc16dhw, {1, 4, 2, 5, 5});
  EXPECT_THROW(conv.prepare(Context{}, vol.view, good.view), henav::Error);
  Context bad_ctx;
  bad_ctx.threads = 0;
  EXPECT_THROW(conv.prepare(bad_ctx, in.view, good.view), henav::Error);
}

TEST(Conv2d, ConsumesChannelSlicesOfOneBuffer) {
  // U-Net concat as a layout: two producers write the halves of one blocked buffer and the
  // consumer reads it whole; and a conv can read one half as a zero-copy slice.
  std::mt19937 rng(henav::ssc::testing::test_seed());
  const Shape whole{1, 48, 1, 7, 9};
  DenseBuffer buf(Layout::Nc16hw, whole), plain(Layout::Nchw, whole);
  henav::ssc::testing::fill_random(buf.view, rng);
  reorder(buf.view, plain.view);
  const TensorView hi = buf.view.channel_slice(16, 32);
  Conv2dParams p;
  p.in_channels = 32;
  p.out_channels = 16;
  auto w = henav::ssc::testing::random_vector(16 * 32 * 9, rng);
  Conv2d conv = Conv2d::create(p, w, {});
  DenseBuffer out(Layout::Nc16hw, {1, 16, 1, 7, 9}), ref(Layout::Nchw, {1, 16, 1, 7, 9});
  conv.prepare(Context{}, hi, out.view);
  conv.run();
  Context rctx;
  rctx.force_reference = true;
  conv.prepare(rctx, plain.view.channel_slice(16, 32), ref.view);
  conv.run();
  const auto e = henav::ssc::testing::compare(ref.view, out.view);
  EXPECT_LE(e.max_abs, 1e-4 * std::max(1.0, e.scale)) << e.str();
}

}  // namespace

// Winograd F(2x2, 3x3) and F(4x4, 3x3) against the reference: every 3x3 dilation-1 case of
// the table (forced, small maps) plus shapes that Auto sends to Winograd F(2x2) (>= 16x16
// outputs) and large maps forced to F(4x4), many work items, odd sizes, batch 2, padding 0 / 1 / 2 and
// channel counts off the 16-blocks. Same tolerances as the direct kernels.
TEST(Conv2dWinograd, MatchesReference) {
  const std::uint32_t seed = henav::ssc::testing::test_seed();
  SCOPED_TRACE(::testing::Message() << "HENAV_TEST_SEED=" << seed);
  std::mt19937 rng(seed);
  struct Case {
    std::string name;
    int n, cin, cout, h, w, pad;
    ConvAlgorithm algo;
  };
  std::vector<Case> cases;
  for (const auto& c : henav::ssc::testing::conv2d_cases())
    if (!c.large && c.kernel == 3 && c.dilation == 1)
      for (ConvAlgorithm a : {ConvAlgorithm::Winograd2x2, ConvAlgorithm::Winograd4x4})
        cases.push_back({c.name, 1, c.cin, c.cout, c.h, c.w, c.padding, a});
  cases.push_back({"auto_16to16_70x66", 1, 16, 16, 70, 66, 1, ConvAlgorithm::Auto});
  cases.push_back({"auto_24to16_16x17", 1, 24, 16, 16, 17, 1, ConvAlgorithm::Auto});
  cases.push_back({"auto_batch2_20to40_65x64", 2, 20, 40, 65, 64, 1, ConvAlgorithm::Auto});
  cases.push_back({"auto_64to48_64x97", 1, 64, 48, 64, 97, 1, ConvAlgorithm::Auto});
  cases.push_back({"auto_16to24_130x129", 1, 16, 24, 130, 129, 1, ConvAlgorithm::Auto});
  cases.push_back({"f4_16to24_130x129", 1, 16, 24, 130, 129, 1, ConvAlgorithm::Winograd4x4});
  cases.push_back({"f4_batch2_32to16_128x131", 2, 32, 16, 128, 131, 1, ConvAlgorithm::Winograd4x4});
  cases.push_back({"f4_64to48_64x97", 1, 64, 48, 64, 97, 1, ConvAlgorithm::Winograd4x4});
  for (ConvAlgorithm a : {ConvAlgorithm::Winograd2x2, ConvAlgorithm::Winograd4x4}) {
    cases.push_back({"pad2_16to32_9x10", 1, 16, 32, 9, 10, 2, a});
    cases.push_back({"pad0_33to17_3x5", 1, 33, 17, 3, 5, 0, a});
    cases.push_back({"odd_48to20_23x37", 1, 48, 20, 23, 37, 1, a});
    // deep layers on small maps: U outweighs the tiles, so 2 threads split the output channels
    cases.push_back({"deep_small_128to96_8x9", 1, 128, 96, 8, 9, 1, a});
    cases.push_back({"deep_small_batch2_64to80_6x7", 2, 64, 80, 6, 7, 1, a});
  }
  const auto acts = {Activation::none(), Activation::relu(), Activation::leaky_relu(0.01f)};
  for (const Case& c : cases) {
    int act_i = 0;
    for (const Activation act : acts) {
      // The big cases run with one activation only, to keep the suite fast.
      if (std::int64_t{c.cin} * c.cout * c.h * c.w > 2'000'000 && act_i++ > 0) break;
      SCOPED_TRACE(::testing::Message() << "case=" << c.name << " algorithm=" << static_cast<int>(c.algo)
                                        << " activation=" << to_string(act.kind));
      Conv2dParams p;
      p.in_channels = c.cin;
      p.out_channels = c.cout;
      p.kernel = 3;
      p.padding = c.pad;
      p.activation = act;
      p.algorithm = c.algo;
      const float wscale = 1.0f / std::sqrt(static_cast<float>(c.cin * 9));
      auto w = henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout) * c.cin * 9, rng, -wscale, wscale);
      auto b = henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout), rng);
      Conv2d conv = Conv2d::create(p, w, b);
      const Shape is{c.n, c.cin, 1, c.h, c.w};
      const Shape os = conv.output_shape(is);
      DenseBuffer in(Layout::Nchw, is), ref(Layout::Nchw, os);
      henav::ssc::testing::fill_random(in.view, rng);
      Context rctx;
      rctx.force_reference = true;
      conv.prepare(rctx, in.view, ref.view);
      conv.run();
      DenseBuffer bin(Layout::Nc16hw, is);
      reorder(in.view, bin.view);
      const bool f4 = c.algo == ConvAlgorithm::Winograd4x4;
      for (const Isa isa : {Isa::Avx512, Isa::Avx2}) {
        if (detect_isa() < isa) continue;
        for (int threads : {1, 2}) {
          SCOPED_TRACE(::testing::Message() << "isa=" << to_string(isa) << " threads=" << threads);
          DenseBuffer bout(Layout::Nc16hw, os);
          henav::ssc::fill(bout.view, std::numeric_limits<float>::quiet_NaN());
          Context ctx;
          ctx.max_isa = isa;
          ctx.threads = threads;
          conv.prepare(ctx, bin.view, bout.view);
          const std::string expected = std::string("conv2d_f32_") + (isa == Isa::Avx512 ? "avx512" : "avx2") +
                                       (f4 ? "_winograd4x4" : "_winograd2x2");
          EXPECT_EQ(std::string(conv.variant()), expected);
          conv.run();
          const auto e = henav::ssc::testing::compare(ref.view, bout.view);
          EXPECT_EQ(e.nonfinite, 0) << e.str();
          EXPECT_LE(e.max_abs, kRelTol * std::max(1.0, e.scale)) << e.str();
          EXPECT_LE(e.nmse, kNmseTol) << e.str();
          EXPECT_TRUE(henav::ssc::testing::padding_is_zero(bout.view));
        }
      }
    }
  }
}

// ConvAlgorithm::Direct keeps the direct kernel on a map Auto would send to Winograd, and a
// 1x1 or dilated conv never uses Winograd.
TEST(Conv2dWinograd, AlgorithmChoice) {
  if (detect_isa() < Isa::Avx2) GTEST_SKIP() << "no SIMD kernels on this CPU";
  const Shape is{1, 16, 1, 64, 64};
  DenseBuffer bin(Layout::Nc16hw, is), bout(Layout::Nc16hw, is);
  Context ctx;
  const bool avx512 = detect_isa() >= Isa::Avx512;
  auto variant = [&](int k, int dil, ConvAlgorithm a) {
    Conv2dParams p;
    p.in_channels = p.out_channels = 16;
    p.kernel = k;
    p.padding = dil * (k / 2);
    p.dilation = dil;
    p.algorithm = a;
    Conv2d c = Conv2d::create(p, std::vector<float>(static_cast<std::size_t>(256 * k * k), 0.1f), {});
    c.prepare(ctx, bin.view, bout.view);
    return std::string(c.variant());
  };
  const std::string direct = avx512 ? "conv_f32_avx512_direct" : "conv_f32_avx2_direct";
  const std::string wino = avx512 ? "conv2d_f32_avx512_winograd2x2" : "conv2d_f32_avx2_winograd2x2";
  const std::string wino4 = avx512 ? "conv2d_f32_avx512_winograd4x4" : "conv2d_f32_avx2_winograd4x4";
  EXPECT_EQ(variant(3, 1, ConvAlgorithm::Auto), wino);
  EXPECT_EQ(variant(3, 1, ConvAlgorithm::Winograd2x2), wino);
  EXPECT_EQ(variant(3, 1, ConvAlgorithm::Direct), direct);
  EXPECT_EQ(variant(3, 1, ConvAlgorithm::Winograd4x4), wino4);
  EXPECT_EQ(variant(1, 1, ConvAlgorithm::Winograd2x2), direct);
  EXPECT_EQ(variant(1, 1, ConvAlgorithm::Winograd4x4), direct);
  EXPECT_EQ(variant(3, 2, ConvAlgorithm::Winograd4x4), direct);
}
