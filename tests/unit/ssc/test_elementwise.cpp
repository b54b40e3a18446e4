#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/activation.hpp"
#include "henav/ssc/ops/batch_norm.hpp"
#include "henav/ssc/ops/elementwise.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::DenseBuffer;

const Layout kLayouts2d[] = {Layout::Nchw, Layout::Nc16hw};

TEST(ActivationOp, MatchesScalarFormAndKeepsPadding) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  const Shape s{1, 21, 1, 5, 7};
  for (const Activation act : {Activation::relu(), Activation::leaky_relu(0.1f), Activation::sigmoid()})
    for (Layout l : kLayouts2d)
      for (int threads : {1, 2}) {
        DenseBuffer x(l, s), y(l, s);
        henav::ssc::testing::fill_random(x.view, rng, -3, 3);
        ActivationOp op = ActivationOp::create(act);
        Context ctx;
        ctx.threads = threads;
        op.prepare(ctx, x.view, y.view);
        op.run();
        for (int c = 0; c < s.c; ++c)
          for (int i = 0; i < 35; ++i)
            EXPECT_FLOAT_EQ(y.view.at(0, c, 0, i / 7, i % 7), apply_activation(act, x.view.at(0, c, 0, i / 7, i % 7)));
        EXPECT_TRUE(henav::ssc::testing::padding_is_zero(y.view)) << to_string(act.kind);
      }
  EXPECT_FLOAT_EQ(apply_activation(Activation::leaky_relu(0.01f), -2.0f), -0.02f);
  EXPECT_FLOAT_EQ(apply_activation(Activation::sigmoid(), 0.0f), 0.5f);
  EXPECT_THROW(ActivationOp::create(Activation::leaky_relu(2.0f)), henav::Error);
}

TEST(BatchNormOp, InputBatchNormPerChannel) {
  BatchNormParams bn;
  bn.gamma = {2.0f, 1.0f, 0.5f};
  bn.beta = {1.0f, 0.0f, -1.0f};
  bn.mean = {0.0f, 1.0f, 2.0f};
  bn.var = {1.0f, 4.0f, 0.25f};
  bn.eps = 0.0001f;
  for (Layout l : kLayouts2d) {
    DenseBuffer x(l, {1, 3, 1, 2, 2}), y(l, {1, 3, 1, 2, 2});
    for (int c = 0; c < 3; ++c)
      for (int i = 0; i < 4; ++i) x.view.at(0, c, 0, i / 2, i % 2) = static_cast<float>(i);
    BatchNormOp op = BatchNormOp::create(bn);
    op.prepare(Context{}, x.view, y.view);
    op.run();
    for (int c = 0; c < 3; ++c)
      for (int i = 0; i < 4; ++i) {
        const std::size_t k = static_cast<std::size_t>(c);
        const float e = (static_cast<float>(i) - bn.mean[k]) / std::sqrt(bn.var[k] + bn.eps) * bn.gamma[k] + bn.beta[k];
        EXPECT_NEAR(y.view.at(0, c, 0, i / 2, i % 2), e, 1e-5f);
      }
    EXPECT_TRUE(henav::ssc::testing::padding_is_zero(y.view));
    DenseBuffer wrong(l, {1, 4, 1, 2, 2});
    EXPECT_THROW(op.prepare(Context{}, wrong.view, wrong.view), henav::Error);
  }
  BatchNormParams bad = bn;
  bad.var.pop_back();
  EXPECT_NE(bad.validate().message().find("var"), std::string::npos);
}

TEST(AddOp, AddsWithFusedRelu) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  const Shape s{1, 19, 3, 4, 5};
  for (Layout l : {Layout::Ncdhw, Layout::Nc16dhw}) {
    DenseBuffer a(l, s), b(l, s), y(l, s);
    henav::ssc::testing::fill_random(a.view, rng);
    henav::ssc::testing::fill_random(b.view, rng);
    AddOp op = AddOp::create(Activation::relu());
    Context ctx;
    ctx.threads = 2;
    op.prepare(ctx, a.view, b.view, y.view);
    op.run();
    for (int c = 0; c < s.c; ++c)
      EXPECT_FLOAT_EQ(y.view.at(0, c, 2, 3, 4), std::max(0.0f, a.view.at(0, c, 2, 3, 4) + b.view.at(0, c, 2, 3, 4)));
    DenseBuffer other(l, {1, 19, 3, 4, 6});
    EXPECT_THROW(op.prepare(ctx, a.view, other.view, y.view), henav::Error);
  }
}

TEST(MaxPoolOp, Pool2dAnd3dMatchNaive) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  MaxPoolOp op = MaxPoolOp::create(MaxPoolParams{});
  for (Layout l : {Layout::Nchw, Layout::Nc16hw, Layout::Ncdhw, Layout::Nc16dhw}) {
    const Shape s{1, 18, is_3d(l) ? 5 : 1, 7, 8};  // odd sizes floor
    const Shape o{1, 18, is_3d(l) ? 2 : 1, 3, 4};
    DenseBuffer x(l, s), y(l, o);
    henav::ssc::testing::fill_random(x.view, rng);
    Context ctx;
    ctx.threads = 2;
    op.prepare(ctx, x.view, y.view);
    op.run();
    const int kd = is_3d(l) ? 2 : 1;
    for (int c = 0; c < 18; ++c)
      for (int z = 0; z < o.d; ++z)
        for (int yy = 0; yy < o.h; ++yy)
          for (int xx = 0; xx < o.w; ++xx) {
            float m = -std::numeric_limits<float>::infinity();
            for (int dz = 0; dz < kd; ++dz)
              for (int dy = 0; dy < 2; ++dy)
                for (int dx = 0; dx < 2; ++dx) m = std::max(m, x.view.at(0, c, z * kd + dz, yy * 2 + dy, xx * 2 + dx));
            EXPECT_EQ(y.view.at(0, c, z, yy, xx), m);
          }
    EXPECT_TRUE(henav::ssc::testing::padding_is_zero(y.view));
    DenseBuffer bad(l, {1, 18, o.d, 3, 3});
    EXPECT_THROW(op.prepare(ctx, x.view, bad.view), henav::Error);
  }
  EXPECT_NE((MaxPoolParams{0, 2}).validate().message().find("kernel"), std::string::npos);
}

TEST(UpsampleBilinearOp, AlignCornersTrue) {
  // 2x2 -> 4x4, align_corners=True: output x=1 samples input 1/3.
  for (Layout l : kLayouts2d) {
    DenseBuffer x(l, {1, 1, 1, 2, 2}), y(l, {1, 1, 1, 4, 4});
    x.view.at(0, 0, 0, 0, 0) = 0;
    x.view.at(0, 0, 0, 0, 1) = 3;
    x.view.at(0, 0, 0, 1, 0) = 6;
    x.view.at(0, 0, 0, 1, 1) = 9;
    UpsampleBilinearOp op = UpsampleBilinearOp::create({});
    op.prepare(Context{}, x.view, y.view);
    op.run();
    EXPECT_FLOAT_EQ(y.view.at(0, 0, 0, 0, 0), 0.0f);
    EXPECT_FLOAT_EQ(y.view.at(0, 0, 0, 0, 1), 1.0f);
    EXPECT_FLOAT_EQ(y.view.at(0, 0, 0, 0, 3), 3.0f);
    EXPECT_FLOAT_EQ(y.view.at(0, 0, 0, 1, 1), 3.0f);
    EXPECT_FLOAT_EQ(y.view.at(0, 0, 0, 3, 3), 9.0f);
    EXPECT_FLOAT_EQ(y.view.at(0, 0, 0, 2, 0), 4.0f);
  }
}

TEST(UpsampleBilinearOp, BlockedMatchesPlain) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  const Shape s{1, 37, 1, 5, 6}, o{1, 37, 1, 10, 12};
  DenseBuffer x(Layout::Nchw, s), y(Layout::Nchw, o), bx(Layout::Nc16hw, s), by(Layout::Nc16hw, o);
  henav::ssc::testing::fill_random(x.view, rng);
  reorder(x.view, bx.view);
  UpsampleBilinearOp op = UpsampleBilinearOp::create({});
  op.prepare(Context{}, x.view, y.view);
  op.run();
  Context ctx;
  ctx.threads = 2;
  op.prepare(ctx, bx.view, by.view);
  op.run();
  EXPECT_LE(henav::ssc::testing::compare(y.view, by.view).max_abs, 1e-6);
  EXPECT_TRUE(henav::ssc::testing::padding_is_zero(by.view));
  DenseBuffer vol(Layout::Ncdhw, {1, 1, 2, 2, 2});
  EXPECT_THROW(op.prepare(Context{}, vol.view, vol.view), henav::Error);
  EXPECT_NE(UpsampleBilinearParams{0}.validate().message().find("scale"), std::string::npos);
}

}  // namespace
