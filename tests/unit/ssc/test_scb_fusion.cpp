#include <gtest/gtest.h>

#include <cmath>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/scb_fusion.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::DenseBuffer;
using henav::ssc::testing::random_vector;

ScbFusionWeights random_weights(int c, std::mt19937& rng) {
  const std::size_t cc = static_cast<std::size_t>(c) * c, n = static_cast<std::size_t>(c);
  const float a = 1.0f / std::sqrt(static_cast<float>(c));
  ScbFusionWeights w;
  w.sem_adapter_weight = random_vector(cc / 2, rng, -a, a);
  w.sem_adapter_bias = random_vector(n, rng, -0.1f, 0.1f);
  w.com_adapter_weight = random_vector(cc / 2, rng, -a, a);
  w.com_adapter_bias = random_vector(n, rng, -0.1f, 0.1f);
  w.bev_att_weight = random_vector(cc, rng, -a, a);
  w.bev_att_bias = random_vector(n, rng);
  w.sem_att_weight = random_vector(cc, rng, -a, a);
  w.sem_att_bias = random_vector(n, rng);
  w.com_att_weight = random_vector(cc, rng, -a, a);
  w.com_att_bias = random_vector(n, rng);
  w.cca.query_weight = random_vector(cc, rng, -a, a);
  w.cca.key_weight = random_vector(cc, rng, -a, a);
  w.cca.value_weight = random_vector(cc, rng, -a, a);
  w.cca.query_bias = random_vector(n, rng, -0.1f, 0.1f);
  w.cca.key_bias = random_vector(n, rng, -0.1f, 0.1f);
  w.cca.value_bias = random_vector(n, rng, -0.1f, 0.1f);
  w.cca.gamma = 0.8f;
  return w;
}

// The oracle: every step of lbscnet-spec 2.3 in double on plain tensors, then the reference CCA.
void reference(const ScbFusionWeights& w, const TensorView& bev, const TensorView& sem,
               const TensorView& com, const TensorView& out) {
  const Shape s = bev.shape();
  const int C = s.c, h2 = C / 2;
  const std::int64_t hw = std::int64_t{s.h} * s.w;
  auto adapter = [&](const std::vector<float>& wt, const std::vector<float>& b, const TensorView& in) {
    std::vector<double> o(static_cast<std::size_t>(C * hw));
    for (int c = 0; c < C; ++c)
      for (int y = 0; y < s.h; ++y)
        for (int x = 0; x < s.w; ++x) {
          double a = b[static_cast<std::size_t>(c)];
          for (int ci = 0; ci < h2; ++ci) a += double(wt[static_cast<std::size_t>(c) * h2 + ci]) * in.at(0, ci, 0, y, x);
          o[static_cast<std::size_t>(c * hw + y * s.w + x)] = a;
        }
    return o;
  };
  std::vector<double> b0(static_cast<std::size_t>(C * hw));
  for (int c = 0; c < C; ++c)
    for (int y = 0; y < s.h; ++y)
      for (int x = 0; x < s.w; ++x) b0[static_cast<std::size_t>(c * hw + y * s.w + x)] = bev.at(0, c, 0, y, x);
  const std::vector<double> t[3] = {b0, adapter(w.sem_adapter_weight, w.sem_adapter_bias, sem),
                                    adapter(w.com_adapter_weight, w.com_adapter_bias, com)};
  const std::vector<float>* aw[3] = {&w.bev_att_weight, &w.sem_att_weight, &w.com_att_weight};
  const std::vector<float>* ab[3] = {&w.bev_att_bias, &w.sem_att_bias, &w.com_att_bias};
  std::vector<double> f(static_cast<std::size_t>(C * hw), 0.0);
  for (int k = 0; k < 3; ++k) {
    std::vector<double> mean(static_cast<std::size_t>(C), 0.0);
    for (int c = 0; c < C; ++c) {
      for (std::int64_t i = 0; i < hw; ++i) mean[static_cast<std::size_t>(c)] += t[k][static_cast<std::size_t>(c * hw + i)];
      mean[static_cast<std::size_t>(c)] /= static_cast<double>(hw);
    }
    for (int o = 0; o < C; ++o) {
      double a = (*ab[k])[static_cast<std::size_t>(o)];
      for (int c = 0; c < C; ++c) a += (*aw[k])[static_cast<std::size_t>(o) * C + c] * mean[static_cast<std::size_t>(c)];
      const double g = 1.0 / (1.0 + std::exp(-a));
      for (std::int64_t i = 0; i < hw; ++i) f[static_cast<std::size_t>(o * hw + i)] += g * t[k][static_cast<std::size_t>(o * hw + i)];
    }
  }
  DenseBuffer fb(Layout::Nchw, s);
  for (std::size_t i = 0; i < f.size(); ++i) fb.data[i] = static_cast<float>(f[i]);
  CrissCrossAttention cca = CrissCrossAttention::create({C}, w.cca);
  Context rctx;
  rctx.force_reference = true;
  cca.prepare(rctx, fb.view, out);
  cca.run();
}

TEST(ScbFusion, MatchesStepByStepReference) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  struct Case { int c, h, w; };
  for (const Case k : {Case{2, 1, 1}, Case{34, 5, 7}, Case{32, 8, 9}, Case{128, 12, 12}, Case{256, 8, 8}}) {
    SCOPED_TRACE(::testing::Message() << "c=" << k.c << " h=" << k.h << " w=" << k.w);
    const ScbFusionWeights w = random_weights(k.c, rng);
    ScbFusion op = ScbFusion::create({k.c}, w);
    const Shape s{1, k.c, 1, k.h, k.w}, hs{1, k.c / 2, 1, k.h, k.w};
    DenseBuffer bev(Layout::Nchw, s), sem(Layout::Nchw, hs), com(Layout::Nchw, hs), ref(Layout::Nchw, s);
    henav::ssc::testing::fill_random(bev.view, rng);
    henav::ssc::testing::fill_random(sem.view, rng);
    henav::ssc::testing::fill_random(com.view, rng);
    reference(w, bev.view, sem.view, com.view, ref.view);
    for (const Layout layout : {Layout::Nchw, Layout::Nc16hw})
      for (const bool force_ref : {true, false}) {
        SCOPED_TRACE(::testing::Message() << to_string(layout) << " force_reference=" << force_ref);
        DenseBuffer b(layout, s), se(layout, hs), co(layout, hs), out(layout, s);
        reorder(bev.view, b.view);
        reorder(sem.view, se.view);
        reorder(com.view, co.view);
        Context ctx;
        ctx.force_reference = force_ref;
        ctx.threads = 2;
        op.prepare(ctx, b.view, se.view, co.view, out.view);
        op.run();
        const auto e = henav::ssc::testing::compare(ref.view, out.view);
        EXPECT_EQ(e.nonfinite, 0) << e.str();
        EXPECT_LE(e.max_abs, 2e-4 * std::max(1.0, e.scale)) << e.str();
        EXPECT_TRUE(henav::ssc::testing::padding_is_zero(out.view));
      }
  }
}

TEST(ScbFusion, RejectsBadInput) {
  EXPECT_NE((ScbFusionParams{3}).validate().message().find("channels"), std::string::npos);
  std::mt19937 rng(1);
  ScbFusionWeights w = random_weights(8, rng);
  {
    auto bad = w;
    bad.com_att_weight.pop_back();
    try {
      ScbFusion::create({8}, bad);
      FAIL() << "no throw";
    } catch (const henav::Error& e) {
      EXPECT_NE(std::string(e.what()).find("com_att"), std::string::npos) << e.what();
    }
    bad = w;
    bad.sem_adapter_weight.resize(64);
    EXPECT_THROW(ScbFusion::create({8}, bad), henav::Error);
  }
  ScbFusion op = ScbFusion::create({8}, w);
  DenseBuffer bev(Layout::Nc16hw, {1, 8, 1, 4, 4}), half(Layout::Nc16hw, {1, 4, 1, 4, 4}),
      wrong(Layout::Nc16hw, {1, 4, 1, 4, 5}), plain(Layout::Nchw, {1, 4, 1, 4, 4}), out(Layout::Nc16hw, {1, 8, 1, 4, 4});
  try {
    op.prepare(Context{}, bev.view, half.view, wrong.view, out.view);
    FAIL() << "no throw";
  } catch (const henav::Error& e) {
    EXPECT_NE(std::string(e.what()).find("com"), std::string::npos) << e.what();
  }
  EXPECT_THROW(op.prepare(Context{}, bev.view, plain.view, half.view, out.view), henav::Error);
  EXPECT_NO_THROW(op.prepare(Context{}, bev.view, half.view, half.view, out.view));
}

}  // namespace
