#include "test_seed.hpp"
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <random>
#include <set>
#include <tuple>

#include "henav/core/error.hpp"
#include "henav/ssc/rulebook.hpp"

using namespace henav::ssc;

namespace {
unsigned test_seed() {
  return static_cast<unsigned>(henav_test::seed_from_env(20240611u));
}

std::shared_ptr<const CoordSet> random_set(std::mt19937& rng, const GridExtent& e, double occupancy,
                                           KeyMapKind kind = KeyMapKind::OpenAddressing) {
  std::vector<Coord> coords;
  std::bernoulli_distribution on(occupancy);
  for (int b = 0; b < e.batch; ++b)
    for (int x = 0; x < e.x; ++x)
      for (int y = 0; y < e.y; ++y)
        for (int z = 0; z < e.z; ++z)
          if (on(rng)) coords.push_back({b, x, y, z});
  std::shuffle(coords.begin(), coords.end(), rng);  // row order must not matter
  return CoordSet::create(e, coords, kind);
}

using PairSet = std::set<std::pair<int, int>>;
PairSet pairs_of(const Rulebook& rb, int k) {
  PairSet s;
  for (std::int64_t p = 0; p < rb.pair_count(k); ++p) s.insert({rb.in_rows(k)[p], rb.out_rows(k)[p]});
  return s;
}
}  // namespace

TEST(Rulebook, MatchesBruteForceAndIsPointSymmetric) {
  std::mt19937 rng(test_seed());
  SCOPED_TRACE("seed " + std::to_string(test_seed()));
  for (int trial = 0; trial < 12; ++trial) {
    const GridExtent e{1 + trial % 2, 5 + trial % 4, 6, 4 + trial % 3};
    const auto cs = random_set(rng, e, 0.05 + 0.05 * (trial % 5),
                               trial % 3 == 0 ? KeyMapKind::StdUnorderedMap : KeyMapKind::OpenAddressing);
    const int ks = trial % 4 == 3 ? 5 : 3;
    const int dil = trial % 5 == 4 ? 2 : 1;
    RulebookGeometry g;
    g.kernel_size = ks;
    g.dilation = dil;
    const Rulebook sym = build_rulebook(*cs, g, RulebookAlgorithm::SymmetricInputCentric);
    const Rulebook out = build_rulebook(*cs, g, RulebookAlgorithm::OutputCentric, 2);
    const int kv = ks * ks * ks, h = ks / 2;
    ASSERT_EQ(sym.kernel_volume(), kv);
    for (int k = 0; k < kv; ++k) {
      const int dz = (k / (ks * ks) - h) * dil, dy = (k / ks % ks - h) * dil, dx = (k % ks - h) * dil;
      PairSet brute;
      for (std::int64_t j = 0; j < cs->size(); ++j) {
        Coord c = cs->coord(j);
        c.x += dx;
        c.y += dy;
        c.z += dz;
        const int i = cs->find(c);
        if (i >= 0) brute.insert({i, static_cast<int>(j)});
      }
      const PairSet s = pairs_of(sym, k);
      EXPECT_EQ(s, brute) << "offset " << k;
      EXPECT_EQ(pairs_of(out, k), brute) << "offset " << k;
      EXPECT_EQ(static_cast<std::size_t>(sym.pair_count(k)), s.size()) << "duplicate pairs at " << k;
      PairSet mirrored;
      for (const auto& pr : pairs_of(sym, kv - 1 - k)) mirrored.insert({pr.second, pr.first});
      EXPECT_EQ(s, mirrored) << "offset " << k << " is not the mirror of " << kv - 1 - k;
      for (const auto& pr : s) EXPECT_EQ(cs->coord(pr.first).b, cs->coord(pr.second).b);
    }
    for (std::int64_t p = 0; p < sym.pair_count(sym.centre()); ++p) {
      EXPECT_EQ(sym.in_rows(sym.centre())[p], p);
      EXPECT_EQ(sym.out_rows(sym.centre())[p], p);
    }
    EXPECT_EQ(sym.total_pairs(), out.total_pairs());
  }
}

TEST(Rulebook, GridBoundariesHaveNoWrapAround) {
  // A full 3x3x3 grid: the corner voxel has exactly 8 neighbours (incl. itself), the centre 27.
  std::vector<Coord> coords;
  for (int x = 0; x < 3; ++x)
    for (int y = 0; y < 3; ++y)
      for (int z = 0; z < 3; ++z) coords.push_back({0, x, y, z});
  // A line along z next to a neighbouring y row must not see it through key wrap-around.
  const auto cs = CoordSet::create(GridExtent{1, 3, 3, 3}, coords);
  const Rulebook rb = build_rulebook(*cs, RulebookGeometry{});
  std::vector<int> per_out(27, 0);
  for (int k = 0; k < 27; ++k)
    for (std::int64_t p = 0; p < rb.pair_count(k); ++p) ++per_out[static_cast<std::size_t>(rb.out_rows(k)[p])];
  EXPECT_EQ(per_out[static_cast<std::size_t>(cs->find({0, 0, 0, 0}))], 8);
  EXPECT_EQ(per_out[static_cast<std::size_t>(cs->find({0, 1, 1, 1}))], 27);
  EXPECT_EQ(per_out[static_cast<std::size_t>(cs->find({0, 2, 1, 0}))], 12);
  EXPECT_EQ(rb.total_pairs(), 8 * 8 + 12 * 12 + 6 * 18 + 27);
  // z = Z-1 and z = 0 of the next y row are adjacent in key space but not in the grid.
  const auto line = CoordSet::create(GridExtent{1, 1, 2, 3}, {{0, 0, 0, 2}, {0, 0, 1, 0}});
  const Rulebook rl = build_rulebook(*line, RulebookGeometry{});
  EXPECT_EQ(rl.total_pairs(), 2);
}

TEST(Rulebook, GeometryValidationNamesTheField) {
  RulebookGeometry g;
  g.kernel_size = 4;
  EXPECT_NE(g.validate().message().find("kernel_size"), std::string::npos);
  g = RulebookGeometry{};
  g.dilation = 0;
  EXPECT_NE(g.validate().message().find("dilation"), std::string::npos);
  g = RulebookGeometry{};
  g.stride = 2;
  EXPECT_NE(g.validate().message().find("stride"), std::string::npos);
  g = RulebookGeometry{};
  g.padding = 0;
  EXPECT_NE(g.validate().message().find("padding"), std::string::npos);
  const auto cs = CoordSet::create(GridExtent{1, 2, 2, 2}, {{0, 0, 0, 0}});
  EXPECT_THROW(build_rulebook(*cs, g), henav::Error);
  g = RulebookGeometry{};
  g.submanifold = false;
  try {
    build_rulebook(*cs, g);
    FAIL();
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), henav::ErrorCode::Unsupported);
  }
}

TEST(Rulebook, CacheReusesByCoordinatesAndGeometry) {
  std::mt19937 rng(test_seed());
  const auto a = random_set(rng, GridExtent{1, 6, 6, 6}, 0.2);
  const auto b = random_set(rng, GridExtent{1, 6, 6, 6}, 0.2);
  RulebookCache cache;
  RulebookGeometry g;
  const auto r1 = cache.get_or_build(a, g);
  const auto r2 = cache.get_or_build(a, g);
  EXPECT_EQ(r1.get(), r2.get());
  EXPECT_EQ(cache.hits(), 1u);
  g.dilation = 2;
  EXPECT_NE(cache.get_or_build(a, g).get(), r1.get());
  g.dilation = 1;
  EXPECT_NE(cache.get_or_build(b, g).get(), r1.get());
  g.kernel_size = 1;
  EXPECT_EQ(cache.get_or_build(a, g)->kernel_volume(), 1);
  EXPECT_EQ(cache.size(), 4u);
  EXPECT_EQ(cache.misses(), 4u);
  cache.clear();
  EXPECT_EQ(cache.size(), 0u);
  EXPECT_EQ(r1->output_rows(), a->size());  // entries outlive the cache through shared_ptr
}
