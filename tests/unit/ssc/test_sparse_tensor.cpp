#include "test_seed.hpp"
#include <gtest/gtest.h>

#include <cstdlib>
#include <random>
#include <set>

#include "henav/core/error.hpp"
#include "henav/ssc/sparse_tensor.hpp"

using namespace henav::ssc;

namespace {
unsigned test_seed() {
  return static_cast<unsigned>(henav_test::seed_from_env(20240611u));
}

template <class F>
henav::ErrorCode code_of(F&& f) {
  try {
    f();
  } catch (const henav::Error& e) {
    return e.code();
  }
  ADD_FAILURE() << "no henav::Error thrown";
  return henav::ErrorCode::Internal;
}
}  // namespace

TEST(SparseTensor, KeysAreExactAndRoundTrip) {
  const GridExtent e{3, 256, 256, 32};
  std::set<std::uint64_t> keys;
  for (int b = 0; b < 3; ++b)
    for (int x : {0, 1, 127, 255})
      for (int y : {0, 3, 255})
        for (int z : {0, 17, 31}) {
          const Coord c{b, x, y, z};
          const std::uint64_t k = e.key(c);
          EXPECT_LT(k, e.volume());
          EXPECT_EQ(e.unkey(k), c);
          EXPECT_TRUE(keys.insert(k).second) << "two voxels share key " << k;
        }
  // A huge grid still gets exact keys near the 62-bit limit.
  const GridExtent big{4, 1 << 20, 1 << 20, 1 << 18};
  const Coord far{3, (1 << 20) - 1, (1 << 20) - 1, (1 << 18) - 1};
  EXPECT_EQ(big.unkey(big.key(far)), far);
  EXPECT_EQ(big.key(far), big.volume() - 1);
}

TEST(SparseTensor, RejectsBadInput) {
  const GridExtent e{1, 4, 4, 4};
  EXPECT_EQ(code_of([&] { CoordSet::create(e, {{0, 4, 0, 0}}); }), henav::ErrorCode::OutOfBounds);
  EXPECT_EQ(code_of([&] { CoordSet::create(e, {{1, 0, 0, 0}}); }), henav::ErrorCode::OutOfBounds);
  EXPECT_EQ(code_of([&] { CoordSet::create(e, {{0, -1, 0, 0}}); }), henav::ErrorCode::OutOfBounds);
  EXPECT_EQ(code_of([&] { CoordSet::create(e, {{0, 1, 2, 3}, {0, 1, 2, 3}}); }), henav::ErrorCode::InvalidInput);
  EXPECT_EQ(code_of([&] { CoordSet::create(e, {{0, 1, 2, 3}, {0, 1, 2, 3}}, KeyMapKind::StdUnorderedMap); }),
            henav::ErrorCode::InvalidInput);
  EXPECT_EQ(code_of([&] { CoordSet::create(GridExtent{1, 0, 4, 4}, {}); }), henav::ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([&] { CoordSet::create(GridExtent{1 << 30, 1 << 30, 1 << 30, 4}, {}); }),
            henav::ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([&] { SparseTensor(nullptr, 3); }), henav::ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([&] { SparseTensor(CoordSet::create(e, {}), 0); }), henav::ErrorCode::InvalidArgument);
}

TEST(SparseTensor, BothKeyMapsFindEveryRowAndNothingElse) {
  std::mt19937 rng(test_seed());
  SCOPED_TRACE("seed " + std::to_string(test_seed()));
  const GridExtent e{2, 40, 30, 20};
  std::vector<Coord> coords;
  std::set<std::uint64_t> used;
  std::uniform_int_distribution<int> bx(0, 1), dx(0, 39), dy(0, 29), dz(0, 19);
  while (coords.size() < 3000) {
    const Coord c{bx(rng), dx(rng), dy(rng), dz(rng)};
    if (used.insert(e.key(c)).second) coords.push_back(c);
  }
  for (KeyMapKind kind : {KeyMapKind::OpenAddressing, KeyMapKind::StdUnorderedMap}) {
    const auto cs = CoordSet::create(e, coords, kind);
    ASSERT_EQ(cs->size(), 3000);
    for (std::int64_t r = 0; r < cs->size(); ++r) EXPECT_EQ(cs->find(coords[static_cast<std::size_t>(r)]), r);
    int absent = 0;
    for (int t = 0; t < 5000; ++t) {
      const Coord c{bx(rng), dx(rng), dy(rng), dz(rng)};
      if (used.count(e.key(c))) continue;
      ++absent;
      EXPECT_EQ(cs->find(c), -1);
    }
    EXPECT_GT(absent, 0);
    EXPECT_EQ(cs->find(Coord{0, 40, 0, 0}), -1);
    EXPECT_EQ(cs->find(Coord{0, -1, 0, 0}), -1);
  }
}

TEST(SparseTensor, FeaturesShareCoordinatesAndDensify) {
  const GridExtent e{1, 2, 3, 4};
  auto cs = CoordSet::create(e, {{0, 1, 2, 3}, {0, 0, 0, 0}});
  SparseTensor t(cs, 2);
  EXPECT_EQ(t.rows(), 2);
  t.row(0)[0] = 1.0f;
  t.row(0)[1] = 2.0f;
  t.row(1)[1] = -3.0f;
  const SparseTensor u = t.with_channels(5);
  EXPECT_EQ(u.coord_set().get(), cs.get());
  EXPECT_EQ(u.channels(), 5);
  const std::vector<float> d = t.to_dense_bcxyz();
  ASSERT_EQ(d.size(), 2u * 24u);
  EXPECT_EQ(d[0 * 24 + (1 * 3 + 2) * 4 + 3], 1.0f);
  EXPECT_EQ(d[1 * 24 + (1 * 3 + 2) * 4 + 3], 2.0f);
  EXPECT_EQ(d[1 * 24 + 0], -3.0f);
  float sum = 0;
  for (float v : d) sum += v;
  EXPECT_EQ(sum, 0.0f);
}
