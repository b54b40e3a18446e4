#include "test_seed.hpp"
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <random>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/bev_projection.hpp"

using namespace henav::ssc;

namespace {
unsigned test_seed() {
  return static_cast<unsigned>(henav_test::seed_from_env(20240611u));
}

std::vector<float> project(const std::shared_ptr<const CoordSet>& cs, const std::vector<float>& f, int ch, bool ref,
                           int threads = 1) {
  BevProjection bev(BevProjectionParams{ch});
  Context ctx;
  ctx.force_reference = ref;
  ctx.threads = threads;
  bev.prepare(ctx, cs);
  std::vector<float> out(bev.output_size(), 123.0f);
  bev.bind(f.data(), out.data());
  bev.run();
  return out;
}
}  // namespace

TEST(BevProjection, MaxOverZWithZeroEmptyColumns) {
  // Grid 2 batches x 3 (x) x 2 (y) x 4 (z); output [2][2][H=2][W=3].
  const auto cs = CoordSet::create(GridExtent{2, 3, 2, 4},
                                   {{0, 1, 0, 0}, {0, 1, 0, 3}, {0, 2, 1, 2}, {1, 0, 0, 1}});
  const std::vector<float> f = {-5.0f, 1.0f,  // (b0, x1, y0)
                                -2.0f, 0.5f,  // same column: max = (-2, 1)
                                7.0f, -8.0f,  // (b0, x2, y1)
                                -1.0f, -3.0f};  // (b1, x0, y0)
  for (bool ref : {true, false}) {
    const auto out = project(cs, f, 2, ref);
    ASSERT_EQ(out.size(), 2u * 2u * 6u);
    auto at = [&](int b, int c, int y, int x) { return out[static_cast<std::size_t>(((b * 2 + c) * 2 + y) * 3 + x)]; };
    EXPECT_EQ(at(0, 0, 0, 1), -2.0f);  // negative maxima stay negative
    EXPECT_EQ(at(0, 1, 0, 1), 1.0f);
    EXPECT_EQ(at(0, 0, 1, 2), 7.0f);
    EXPECT_EQ(at(0, 1, 1, 2), -8.0f);
    EXPECT_EQ(at(1, 0, 0, 0), -1.0f);
    EXPECT_EQ(at(1, 1, 0, 0), -3.0f);
    EXPECT_EQ(at(0, 0, 0, 0), 0.0f);  // empty columns are 0
    EXPECT_EQ(at(1, 1, 1, 2), 0.0f);
  }
  EXPECT_THROW(BevProjection(BevProjectionParams{0}), henav::Error);
  EXPECT_NE(BevProjectionParams{0}.validate().message().find("channels"), std::string::npos);
}

TEST(BevProjection, MatchesNaiveOnRandomSets) {
  std::mt19937 rng(test_seed());
  SCOPED_TRACE("seed " + std::to_string(test_seed()));
  const GridExtent e{1, 32, 24, 8};
  std::vector<Coord> coords;
  std::bernoulli_distribution on(0.1);
  for (int x = 0; x < e.x; ++x)
    for (int y = 0; y < e.y; ++y)
      for (int z = 0; z < e.z; ++z)
        if (on(rng)) coords.push_back({0, x, y, z});
  std::shuffle(coords.begin(), coords.end(), rng);
  const auto cs = CoordSet::create(e, coords);
  const int ch = 19;
  std::normal_distribution<float> nd;
  std::vector<float> f(coords.size() * ch);
  for (float& v : f) v = nd(rng);
  std::map<std::pair<int, int>, std::vector<float>> naive;
  for (std::size_t r = 0; r < coords.size(); ++r) {
    auto& col = naive[{coords[r].y, coords[r].x}];
    if (col.empty()) col.assign(f.begin() + static_cast<long>(r * ch), f.begin() + static_cast<long>((r + 1) * ch));
    for (int c = 0; c < ch; ++c) col[static_cast<std::size_t>(c)] = std::max(col[static_cast<std::size_t>(c)], f[r * ch + static_cast<std::size_t>(c)]);
  }
  const auto a = project(cs, f, ch, true);
  const auto b = project(cs, f, ch, false);
  EXPECT_EQ(a, b);
  EXPECT_EQ(project(cs, f, ch, false, 2), a);  // threads split cells and planes
  EXPECT_EQ(project(cs, f, ch, false, 3), a);
  for (int c = 0; c < ch; ++c)
    for (int y = 0; y < e.y; ++y)
      for (int x = 0; x < e.x; ++x) {
        const auto it = naive.find({y, x});
        const float expect = it == naive.end() ? 0.0f : it->second[static_cast<std::size_t>(c)];
        ASSERT_EQ(b[(static_cast<std::size_t>(c) * e.y + y) * e.x + x], expect);
      }
}

// Two batches, whole empty map lines (y) in both, and one op reused for a second, different
// coordinate set (the line buffers and line index are rebuilt by prepare): the fast path
// equals the reference for 1-3 threads.
TEST(BevProjection, BatchesEmptyLinesAndReuse) {
  std::mt19937 rng(test_seed() + 1);
  SCOPED_TRACE("seed " + std::to_string(test_seed()));
  const GridExtent e{2, 13, 10, 5};
  std::normal_distribution<float> nd;
  const int ch = 33;
  BevProjection bev(BevProjectionParams{ch});
  for (int round = 0; round < 2; ++round) {
    std::vector<Coord> coords;
    std::bernoulli_distribution on(round == 0 ? 0.2 : 0.05);
    for (int b = 0; b < e.batch; ++b)
      for (int y = 0; y < e.y; ++y) {
        if (y % 3 == round) continue;  // empty lines
        for (int x = 0; x < e.x; ++x)
          for (int z = 0; z < e.z; ++z)
            if (on(rng)) coords.push_back({b, x, y, z});
      }
    std::shuffle(coords.begin(), coords.end(), rng);
    const auto cs = CoordSet::create(e, coords);
    std::vector<float> f(coords.size() * ch);
    for (float& v : f) v = nd(rng);
    const auto ref = project(cs, f, ch, true);
    for (int threads : {1, 2, 3}) {
      SCOPED_TRACE("round " + std::to_string(round) + " threads " + std::to_string(threads));
      Context ctx;
      ctx.threads = threads;
      bev.prepare(ctx, cs);
      std::vector<float> out(bev.output_size(), 123.0f);
      bev.bind(f.data(), out.data());
      bev.run();
      EXPECT_EQ(out, ref);
    }
  }
}
