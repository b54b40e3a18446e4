// SGFE (CSGA): the optimised and reference variants against an independent in-test model of
// lbscnet-spec.md §2.1 (std::map grouping, double), on many seeded shapes.
#include "test_seed.hpp"
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/sgfe.hpp"

using namespace henav::ssc;

namespace {

std::vector<float> uniform(std::mt19937& rng, std::size_t n, float a) {
  std::uniform_real_distribution<float> d(-a, a);
  std::vector<float> v(n);
  for (float& x : v) x = d(rng);
  return v;
}

// y = act(W x + b) in double for one row.
std::vector<double> lin(const std::vector<double>& x, const std::vector<float>& w, const std::vector<float>* b, int out,
                        int act) {
  const std::size_t in = x.size();
  std::vector<double> y(static_cast<std::size_t>(out));
  for (int o = 0; o < out; ++o) {
    double acc = b ? (*b)[static_cast<std::size_t>(o)] : 0.0;
    for (std::size_t i = 0; i < in; ++i) acc += w[static_cast<std::size_t>(o) * in + i] * x[i];
    if (act == 1) acc = std::max(acc, 0.0);
    if (act == 2) acc = 1.0 / (1.0 + std::exp(-acc));
    y[static_cast<std::size_t>(o)] = acc;
  }
  return y;
}

std::vector<double> model(const CoordSet& cs, const std::vector<float>& x, const SgfeParams& p, const SgfeWeights& w) {
  const int ci = p.in_channels, cr = p.reduce_channels, co = p.out_channels, h = cr / 2;
  const std::size_t n = static_cast<std::size_t>(cs.size());
  std::vector<std::vector<double>> r(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<double> xi(x.begin() + static_cast<std::ptrdiff_t>(i * static_cast<std::size_t>(ci)),
                           x.begin() + static_cast<std::ptrdiff_t>((i + 1) * static_cast<std::size_t>(ci)));
    r[i] = lin(xi, w.reduce_w, &w.reduce_b, cr, 1);
  }
  std::vector<std::vector<std::vector<double>>> ctx(p.pool_scales.size(), std::vector<std::vector<double>>(n));
  for (std::size_t k = 0; k < p.pool_scales.size(); ++k) {
    const int ps = p.pool_scales[k];
    using Key = std::tuple<int, int, int, int>;
    std::map<Key, std::pair<std::vector<double>, int>> groups;
    auto key = [&](std::size_t i) {
      const Coord& c = cs.coord(static_cast<std::int64_t>(i));
      return Key{c.b, c.x / ps, c.y / ps, c.z / ps};
    };
    for (std::size_t i = 0; i < n; ++i) {
      auto& g = groups[key(i)];
      if (g.first.empty()) g.first.assign(static_cast<std::size_t>(cr), 0.0);
      for (int c = 0; c < cr; ++c) g.first[static_cast<std::size_t>(c)] += r[i][static_cast<std::size_t>(c)];
      ++g.second;
    }
    for (std::size_t i = 0; i < n; ++i) {
      auto m = groups[key(i)];
      for (double& v : m.first) v /= m.second;
      ctx[k][i] = lin(m.first, w.ctx_w[k], &w.ctx_b[k], h, 1);
    }
  }
  std::vector<double> out(n * static_cast<std::size_t>(co));
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<double> s(static_cast<std::size_t>(h), 0.0), u(static_cast<std::size_t>(h), 0.0);
    for (auto& c : ctx)
      for (int j = 0; j < h; ++j) s[static_cast<std::size_t>(j)] += c[i][static_cast<std::size_t>(j)];
    const auto z = lin(s, w.fc_w, nullptr, h, 1);
    for (std::size_t k = 0; k < ctx.size(); ++k) {
      const auto a = lin(z, w.gate_w[k], &w.gate_b[k], h, 2);
      for (int j = 0; j < h; ++j) u[static_cast<std::size_t>(j)] += a[static_cast<std::size_t>(j)] * ctx[k][i][static_cast<std::size_t>(j)];
    }
    auto ru = r[i];
    const auto uo = lin(u, w.out_fc_w, nullptr, cr, 0);
    ru.insert(ru.end(), uo.begin(), uo.end());
    const auto t = lin(lin(ru, w.lin0_w, nullptr, cr, 1), w.lin2_w, &w.lin2_b, co, 0);
    std::copy(t.begin(), t.end(), out.begin() + static_cast<std::ptrdiff_t>(i * static_cast<std::size_t>(co)));
  }
  return out;
}

SgfeWeights random_weights(std::mt19937& rng, const SgfeParams& p) {
  const auto ci = static_cast<std::size_t>(p.in_channels), cr = static_cast<std::size_t>(p.reduce_channels),
             co = static_cast<std::size_t>(p.out_channels), h = cr / 2;
  SgfeWeights w;
  const float a = 0.6f;
  w.reduce_w = uniform(rng, cr * ci, a / std::sqrt(static_cast<float>(ci)) * 1.7f);
  w.reduce_b = uniform(rng, cr, 0.2f);
  for (std::size_t k = 0; k < p.pool_scales.size(); ++k) {
    w.ctx_w.push_back(uniform(rng, h * cr, 1.0f / std::sqrt(static_cast<float>(cr)) * 1.7f));
    w.ctx_b.push_back(uniform(rng, h, 0.2f));
    w.gate_w.push_back(uniform(rng, h * h, 1.0f));
    w.gate_b.push_back(uniform(rng, h, 0.5f));
  }
  w.fc_w = uniform(rng, h * h, 1.0f / std::sqrt(static_cast<float>(h)) * 1.7f);
  w.out_fc_w = uniform(rng, cr * h, 1.0f / std::sqrt(static_cast<float>(h)) * 1.7f);
  w.lin0_w = uniform(rng, cr * 2 * cr, 1.0f / std::sqrt(static_cast<float>(2 * cr)) * 1.7f);
  w.lin2_w = uniform(rng, co * cr, 1.0f / std::sqrt(static_cast<float>(cr)) * 1.7f);
  w.lin2_b = uniform(rng, co, 0.2f);
  return w;
}

}  // namespace

TEST(Sgfe, MatchesModelOnSeededShapes) {
  const unsigned seed = static_cast<unsigned>(henav_test::seed_from_env(20261213u));
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  struct Case { int ci, cr, co, x, y, z; double occ; std::vector<int> ps; };
  const std::vector<Case> cases = {
      {32, 32, 64, 24, 24, 8, 0.05, {2, 4, 6, 8}}, {16, 16, 32, 17, 9, 5, 0.2, {2, 4, 6, 8}},
      {8, 8, 16, 8, 8, 8, 0.5, {2, 4}},            {4, 4, 8, 4, 4, 4, 1.0, {2, 4, 6, 8}},
      {12, 6, 20, 13, 7, 3, 0.3, {3}},             {64, 64, 128, 16, 16, 4, 0.08, {2, 4, 6, 8}},
      {20, 10, 7, 9, 11, 6, 0.15, {1, 5, 8}},      {2, 2, 1, 6, 6, 6, 0.02, {2}}};
  for (std::size_t t = 0; t < cases.size(); ++t) {
    const Case& c = cases[t];
    SCOPED_TRACE("case " + std::to_string(t));
    GridExtent e{t % 2 ? 2 : 1, c.x, c.y, c.z};
    std::vector<Coord> coords;
    std::bernoulli_distribution on(c.occ);
    for (int b = 0; b < e.batch; ++b)
      for (int x = 0; x < e.x; ++x)
        for (int y = 0; y < e.y; ++y)
          for (int z = 0; z < e.z; ++z)
            if (on(rng)) coords.push_back({b, x, y, z});
    coords.push_back({e.batch - 1, e.x - 1, e.y - 1, e.z - 1});
    std::sort(coords.begin(), coords.end(), [](const Coord& a, const Coord& b) {
      return std::tie(a.b, a.x, a.y, a.z) < std::tie(b.b, b.x, b.y, b.z);
    });
    coords.erase(std::unique(coords.begin(), coords.end()), coords.end());
    std::shuffle(coords.begin(), coords.end(), rng);  // row order must not matter
    const auto cs = CoordSet::create(e, coords);
    SgfeParams p;
    p.in_channels = c.ci;
    p.reduce_channels = c.cr;
    p.out_channels = c.co;
    p.pool_scales = c.ps;
    const SgfeWeights w = random_weights(rng, p);
    const auto x = uniform(rng, coords.size() * static_cast<std::size_t>(c.ci), 1.5f);
    const auto want = model(*cs, x, p, w);
    double scale = 0;
    for (double v : want) scale = std::max(scale, std::fabs(v));
    for (int variant = 0; variant < 3; ++variant) {
      Context ctx;
      ctx.force_reference = variant == 0;
      ctx.threads = variant == 2 ? 2 : 1;
      Sgfe op = Sgfe::create(p, w);
      op.prepare(ctx, cs);
      std::vector<float> y(coords.size() * static_cast<std::size_t>(c.co), -7.0f);
      op.bind(x.data(), y.data());
      op.run();
      double err = 0;
      for (std::size_t i = 0; i < y.size(); ++i) err = std::max(err, std::fabs(y[i] - want[i]));
      EXPECT_LE(err, (variant == 0 ? 1e-6 : 2e-5) * std::max(1.0, scale)) << op.variant() << " threads " << ctx.threads;
      EXPECT_GT(op.macs(), 0);
    }
  }
}

TEST(Sgfe, RejectsBadParamsAndWeights) {
  SgfeParams p;
  p.reduce_channels = 3;
  EXPECT_FALSE(p.validate());
  p = SgfeParams{};
  p.pool_scales = {};
  EXPECT_FALSE(p.validate());
  p = SgfeParams{};
  std::mt19937 rng(1);
  SgfeWeights w = random_weights(rng, p);
  w.lin2_b.pop_back();
  try {
    (void)Sgfe::create(p, w);
    FAIL() << "expected henav::Error";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), henav::ErrorCode::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("lin2_b"), std::string::npos);
  }
}
