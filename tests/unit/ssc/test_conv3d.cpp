#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/conv3d.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::BinaryConvCase;
using henav::ssc::testing::Conv3dCase;
using henav::ssc::testing::DenseBuffer;

constexpr double kRelTol = 1e-4;
constexpr double kNmseTol = 1e-9;

std::vector<std::pair<Isa, const char*>> variants() {
  std::vector<std::pair<Isa, const char*>> v;
  if (detect_isa() >= Isa::Avx512) v.emplace_back(Isa::Avx512, "conv_f32_avx512_direct");
  if (detect_isa() >= Isa::Avx2) v.emplace_back(Isa::Avx2, "conv_f32_avx2_direct");
  v.emplace_back(Isa::Scalar, "conv_f32_ref");
  return v;
}

class Conv3dShapes : public ::testing::TestWithParam<Conv3dCase> {};

TEST_P(Conv3dShapes, VariantsMatchReference) {
  const Conv3dCase c = GetParam();
  const std::uint32_t seed = henav::ssc::testing::test_seed();
  SCOPED_TRACE(::testing::Message() << "HENAV_TEST_SEED=" << seed << " case=" << c.name);
  std::mt19937 rng(seed);
  const int k = c.kernel;
  const float wscale = 1.0f / std::sqrt(static_cast<float>(c.cin * k * k * k));
  Conv3dParams p;
  p.in_channels = c.cin;
  p.out_channels = c.cout;
  p.kernel = k;
  p.padding = c.padding;
  p.dilation = c.dilation;
  p.activation = Activation::relu();
  auto w = henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout) * c.cin * k * k * k, rng,
                                             -wscale, wscale);
  auto b = henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout), rng);
  Conv3d conv = Conv3d::create(p, w, b);
  const Shape is{1, c.cin, c.d, c.h, c.w};
  const Shape os = conv.output_shape(is);
  DenseBuffer in(Layout::Ncdhw, is), ref(Layout::Ncdhw, os), bin(Layout::Nc16dhw, is);
  henav::ssc::testing::fill_random(in.view, rng);
  Context rctx;
  rctx.force_reference = true;
  conv.prepare(rctx, in.view, ref.view);
  conv.run();
  reorder(in.view, bin.view);
  const bool small = conv.macs(is) < 3'000'000;
  for (const auto& [isa, name] : variants()) {
    if (isa == Isa::Scalar && !small) continue;
    for (int threads : {1, 2}) {
      SCOPED_TRACE(::testing::Message() << "isa=" << to_string(isa) << " threads=" << threads);
      DenseBuffer bout(Layout::Nc16dhw, os);
      fill(bout.view, std::numeric_limits<float>::quiet_NaN());
      Context ctx;
      ctx.max_isa = isa;
      ctx.threads = threads;
      conv.prepare(ctx, bin.view, bout.view);
      EXPECT_STREQ(conv.variant(), name);
      conv.run();
      const auto e = henav::ssc::testing::compare(ref.view, bout.view);
      EXPECT_EQ(e.nonfinite, 0) << e.str();
      EXPECT_LE(e.max_abs, kRelTol * std::max(1.0, e.scale)) << e.str();
      EXPECT_LE(e.nmse, kNmseTol) << e.str();
      EXPECT_TRUE(henav::ssc::testing::padding_is_zero(bout.view));
    }
  }
}

template <class Case>
std::vector<Case> unit(const std::vector<Case>& all) {
  std::vector<Case> out;
  for (const auto& c : all)
    if (!c.large) out.push_back(c);
  return out;
}

INSTANTIATE_TEST_SUITE_P(Table, Conv3dShapes, ::testing::ValuesIn(unit(henav::ssc::testing::conv3d_cases())),
                         [](const ::testing::TestParamInfo<Conv3dCase>& i) { return std::string(i.param.name); });

TEST(Conv3d, HandComputedCentreAndCorner) {
  // 3x3x3 input of ones, all-ones kernel, pad 1: centre sees 27 taps, a corner 8.
  Conv3dParams p;
  p.in_channels = 1;
  p.out_channels = 1;
  Conv3d conv = Conv3d::create(p, std::vector<float>(27, 1.0f), {-1.0f});
  const Shape s{1, 1, 3, 3, 3};
  DenseBuffer in(Layout::Ncdhw, s), bin(Layout::Nc16dhw, s), out(Layout::Nc16dhw, s);
  for (auto& v : in.data) v = 1.0f;
  reorder(in.view, bin.view);
  for (const auto& [isa, name] : variants()) {
    Context ctx;
    ctx.max_isa = isa;
    conv.prepare(ctx, bin.view, out.view);
    conv.run();
    EXPECT_FLOAT_EQ(out.view.at(0, 0, 1, 1, 1), 26.0f) << name;
    EXPECT_FLOAT_EQ(out.view.at(0, 0, 0, 0, 0), 7.0f) << name;
    EXPECT_FLOAT_EQ(out.view.at(0, 0, 0, 1, 1), 17.0f) << name;
  }
}

TEST(Conv3d, RejectsBadParamsAndShapes) {
  Conv3dParams p;
  p.in_channels = 16;
  p.out_channels = 16;
  p.kernel = 4;
  EXPECT_NE(p.validate().message().find("kernel"), std::string::npos);
  p.kernel = 3;
  p.padding = 5;
  EXPECT_NE(p.validate().message().find("padding"), std::string::npos);
  p.padding = 1;
  Conv3d conv = Conv3d::create(p, std::vector<float>(16 * 16 * 27), {});
  DenseBuffer in(Layout::Nc16dhw, {1, 16, 4, 5, 6}), out(Layout::Nc16dhw, {1, 16, 4, 5, 5});
  EXPECT_THROW(conv.prepare(Context{}, in.view, out.view), henav::Error);
  DenseBuffer flat(Layout::Nc16hw, {1, 16, 1, 5, 6});
  EXPECT_THROW(conv.prepare(Context{}, flat.view, flat.view), henav::Error);
}

// ---- binary input layer ----

class BinaryConvShapes : public ::testing::TestWithParam<BinaryConvCase> {};

TEST_P(BinaryConvShapes, FastPathMatchesDenseReference) {
  const BinaryConvCase c = GetParam();
  const std::uint32_t seed = henav::ssc::testing::test_seed();
  SCOPED_TRACE(::testing::Message() << "HENAV_TEST_SEED=" << seed << " case=" << c.name);
  std::mt19937 rng(seed);
  Conv3dBinaryInputParams p;
  p.out_channels = c.cout;
  p.kernel = c.kernel;
  p.stride = c.stride;
  p.padding = c.padding;
  const std::size_t taps = static_cast<std::size_t>(c.kernel) * c.kernel * c.kernel;
  auto w = henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout) * taps, rng);
  auto b = henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout), rng);
  Conv3dBinaryInput conv = Conv3dBinaryInput::create(p, w, b);
  const Shape is{1, 1, c.d, c.h, c.w};
  const Shape os = conv.output_shape(is);
  DenseBuffer in(Layout::Ncdhw, is), ref(Layout::Ncdhw, os);
  std::bernoulli_distribution occ(c.occupancy);
  for (auto& v : in.data) v = occ(rng) ? 1.0f : 0.0f;
  Context rctx;
  rctx.force_reference = true;
  conv.prepare(rctx, in.view, ref.view, nullptr);
  EXPECT_STREQ(conv.variant(), "conv_f32_ref");
  conv.run();
  henav::ssc::detail::AlignedFloats ws(conv.workspace_bytes(is) / sizeof(float) + 16);
  for (int threads : {1, 2}) {
    DenseBuffer out(Layout::Nc16dhw, os);
    fill(out.view, std::numeric_limits<float>::quiet_NaN());
    Context ctx;
    ctx.threads = threads;
    conv.prepare(ctx, in.view, out.view, ws.data());
    EXPECT_STREQ(conv.variant(), "conv3d_binary_f32_scatter");
    conv.run();
    const auto e = henav::ssc::testing::compare(ref.view, out.view);
    EXPECT_EQ(e.nonfinite, 0) << e.str();
    EXPECT_LE(e.max_abs, kRelTol * std::max(1.0, e.scale)) << e.str();
    EXPECT_TRUE(henav::ssc::testing::padding_is_zero(out.view));
  }
}

INSTANTIATE_TEST_SUITE_P(Table, BinaryConvShapes,
                         ::testing::ValuesIn(unit(henav::ssc::testing::binary_conv_cases())),
                         [](const ::testing::TestParamInfo<BinaryConvCase>& i) { return std::string(i.param.name); });

TEST(Conv3dBinaryInput, HandComputedSingleVoxel) {
  // One occupied voxel at (1,1,1) of a 3x3x3 grid, k3 s1 p1, weight(tap) = tap index:
  // output (z,y,x) sees it through tap (1+1-z, 1+1-y, 1+1-x)... i.e. kz = 2 - z etc.
  Conv3dBinaryInputParams p;
  p.out_channels = 1;
  p.kernel = 3;
  p.stride = 1;
  p.padding = 1;
  p.activation = Activation::none();
  std::vector<float> w(27);
  for (int i = 0; i < 27; ++i) w[static_cast<std::size_t>(i)] = static_cast<float>(i);
  Conv3dBinaryInput conv = Conv3dBinaryInput::create(p, w, {100.0f});
  const Shape s{1, 1, 3, 3, 3};
  DenseBuffer in(Layout::Ncdhw, s), out(Layout::Nc16dhw, s);
  in.view.at(0, 0, 1, 1, 1) = 1.0f;
  henav::ssc::detail::AlignedFloats ws(64);
  conv.prepare(Context{}, in.view, out.view, ws.data());
  conv.run();
  for (int z = 0; z < 3; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 3; ++x)
        EXPECT_FLOAT_EQ(out.view.at(0, 0, z, y, x), 100.0f + static_cast<float>(((2 - z) * 3 + 2 - y) * 3 + 2 - x));
}

TEST(Conv3dBinaryInput, RejectsBadParams) {
  Conv3dBinaryInputParams p;
  EXPECT_TRUE(p.validate().is_ok());
  p.stride = 0;
  EXPECT_NE(p.validate().message().find("stride"), std::string::npos);
  p.stride = 2;
  p.kernel = 8;
  EXPECT_NE(p.validate().message().find("kernel"), std::string::npos);
  p.kernel = 7;
  Conv3dBinaryInput conv = Conv3dBinaryInput::create(p, std::vector<float>(16 * 343), {});
  DenseBuffer in(Layout::Ncdhw, {1, 2, 8, 8, 8}), out(Layout::Nc16dhw, {1, 16, 4, 4, 4});
  EXPECT_THROW(conv.prepare(Context{}, in.view, out.view, nullptr), henav::Error);  // 2 channels
  DenseBuffer in1(Layout::Ncdhw, {1, 1, 8, 8, 8});
  EXPECT_THROW(conv.prepare(Context{}, in1.view, out.view, nullptr), henav::Error);  // no workspace
}

}  // namespace
