#include <gtest/gtest.h>

#include <cmath>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/channel_attention.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::DenseBuffer;

// Straight from the formula: sigmoid(W mean(t) + b).
std::vector<double> expected_gates(const TensorView& t, const std::vector<float>& w, const std::vector<float>& b) {
  const Shape s = t.shape();
  std::vector<double> g(static_cast<std::size_t>(s.n) * s.c);
  for (int n = 0; n < s.n; ++n) {
    std::vector<double> mean(static_cast<std::size_t>(s.c), 0.0);
    for (int c = 0; c < s.c; ++c) {
      for (int y = 0; y < s.h; ++y)
        for (int x = 0; x < s.w; ++x) mean[static_cast<std::size_t>(c)] += t.at(n, c, 0, y, x);
      mean[static_cast<std::size_t>(c)] /= static_cast<double>(s.h) * s.w;
    }
    for (int o = 0; o < s.c; ++o) {
      double a = b[static_cast<std::size_t>(o)];
      for (int c = 0; c < s.c; ++c) a += w[static_cast<std::size_t>(o) * s.c + c] * mean[static_cast<std::size_t>(c)];
      g[static_cast<std::size_t>(n) * s.c + o] = 1.0 / (1.0 + std::exp(-a));
    }
  }
  return g;
}

TEST(ChannelAttention, MatchesFormulaAndScales) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  struct Case { int n, c, h, w; };
  for (const Case k : {Case{1, 1, 1, 1}, Case{1, 5, 3, 7}, Case{2, 20, 9, 4}, Case{1, 128, 16, 16}, Case{1, 512, 4, 4}}) {
    SCOPED_TRACE(::testing::Message() << "c=" << k.c << " h=" << k.h << " w=" << k.w);
    auto w = henav::ssc::testing::random_vector(static_cast<std::size_t>(k.c) * k.c, rng, -0.3f, 0.3f);
    auto b = henav::ssc::testing::random_vector(static_cast<std::size_t>(k.c), rng);
    ChannelAttention op = ChannelAttention::create({k.c}, w, b);
    const Shape s{k.n, k.c, 1, k.h, k.w};
    for (const Layout layout : {Layout::Nchw, Layout::Nc16hw})
      for (int threads : {1, 2}) {
        DenseBuffer t(layout, s), y(layout, s);
        henav::ssc::testing::fill_random(t.view, rng);
        henav::ssc::fill(y.view, 7.0f);
        std::vector<float> gates(static_cast<std::size_t>(k.n) * k.c, -1.0f);
        Context ctx;
        ctx.threads = threads;
        op.prepare(ctx, t.view, gates.data(), y.view);
        op.run();
        const auto g = expected_gates(t.view, w, b);
        for (std::size_t i = 0; i < g.size(); ++i) EXPECT_NEAR(gates[i], g[i], 1e-6) << i;
        for (int n = 0; n < k.n; ++n)
          for (int c = 0; c < k.c; ++c)
            for (int yy = 0; yy < k.h; ++yy)
              for (int x = 0; x < k.w; ++x)
                ASSERT_FLOAT_EQ(y.view.at(n, c, 0, yy, x),
                                t.view.at(n, c, 0, yy, x) * gates[static_cast<std::size_t>(n) * k.c + c]);
        EXPECT_TRUE(henav::ssc::testing::padding_is_zero(y.view));
      }
  }
}

TEST(ChannelAttention, RejectsBadInput) {
  ChannelAttentionParams p;
  EXPECT_NE(p.validate().message().find("channels"), std::string::npos);
  EXPECT_THROW(ChannelAttention::create({4}, std::vector<float>(15), {}), henav::Error);
  EXPECT_THROW(ChannelAttention::create({4}, std::vector<float>(16), std::vector<float>(3)), henav::Error);
  ChannelAttention op = ChannelAttention::create({4}, std::vector<float>(16), {});
  DenseBuffer t(Layout::Nchw, {1, 5, 1, 3, 3}), ok(Layout::Nchw, {1, 4, 1, 3, 3}), y(Layout::Nchw, {1, 4, 1, 3, 4});
  float g[8];
  EXPECT_THROW(op.prepare(Context{}, t.view, g), henav::Error);
  EXPECT_THROW(op.prepare(Context{}, ok.view, nullptr), henav::Error);
  EXPECT_THROW(op.prepare(Context{}, ok.view, g, y.view), henav::Error);
  EXPECT_NO_THROW(op.prepare(Context{}, ok.view, g));
  op.run();
  for (int i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(g[i], 0.5f);  // zero weights: sigmoid(0)
}

}  // namespace
