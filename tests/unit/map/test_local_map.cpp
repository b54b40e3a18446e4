#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "henav/core/error.hpp"
#include "henav/map/local_map.hpp"
#include "map_test_util.hpp"

namespace henav::map {
namespace {

using test::key;
using test::naive_inflated;

TEST(MapOptions, DefaultsValidate) {
  const LocalMapOptions o;
  EXPECT_TRUE(o.validate().is_ok()) << o.validate().message();
  EXPECT_EQ(o.inflation_cells(), 1);
  const LocalMap map(o);
  EXPECT_EQ(map.dims(), Eigen::Vector3i(128, 128, 32));
}

TEST(MapOptions, BadFieldIsNamed) {
  auto expect_bad = [](LocalMapOptions o, const char* field) {
    const Status st = o.validate();
    EXPECT_FALSE(st.is_ok()) << field;
    EXPECT_NE(st.message().find(field), std::string::npos) << st.message();
    try {
      LocalMap m(o);
      ADD_FAILURE() << "constructor accepted bad " << field;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
    }
  };
  LocalMapOptions o;
  o.resolution = 0.0;
  expect_bad(o, "resolution");
  o = {};
  o.resolution = std::numeric_limits<double>::quiet_NaN();
  expect_bad(o, "resolution");
  o = {};
  o.size.z() = -1.0;
  expect_bad(o, "size");
  o = {};
  o.size = Eigen::Vector3d(1000, 1000, 100);
  expect_bad(o, "size");
  o = {};
  o.ceiling_height = -1.0;
  expect_bad(o, "ceiling_height");
  o = {};
  o.p_hit = 0.4;
  expect_bad(o, "p_hit");
  o = {};
  o.p_miss = 0.6;
  expect_bad(o, "p_miss");
  o = {};
  o.p_min = 0.95;
  expect_bad(o, "p_min");
  o = {};
  o.p_occ = 0.95;
  expect_bad(o, "p_occ");
  o = {};
  o.max_ray_length = 0.05;
  expect_bad(o, "max_ray_length");
  o = {};
  o.depth_max = 0.1;
  expect_bad(o, "depth_max");
  o = {};
  o.pixel_skip = 0;
  expect_bad(o, "pixel_skip");
  o = {};
  o.inflation_radius = -0.1;
  expect_bad(o, "inflation_radius");
  o = {};
  o.inflation_radius = 5.0;
  expect_bad(o, "inflation_radius");
  o = {};
  o.prediction_max_age = -1.0;
  expect_bad(o, "prediction_max_age");
}

TEST(MapOptions, InflationRoundsUpToWholeCells) {
  LocalMapOptions o;
  o.inflation_radius = 0.08;
  EXPECT_EQ(o.inflation_cells(), 1);
  o.inflation_radius = 0.1;
  EXPECT_EQ(o.inflation_cells(), 1);
  o.inflation_radius = 0.11;
  EXPECT_EQ(o.inflation_cells(), 2);
  o.inflation_radius = 0.2;
  EXPECT_EQ(o.inflation_cells(), 2);
  o.inflation_radius = 0.3;
  EXPECT_EQ(o.inflation_cells(), 3);
  o.inflation_radius = 0.0;
  EXPECT_EQ(o.inflation_cells(), 0);
}

TEST(LocalMap, DefaultWindowCoversFloorToCeiling) {
  const LocalMap map({}, Eigen::Vector3d(1.0, 2.0, 0.2));
  const Aabb b = map.bounds();
  EXPECT_NEAR(b.max.x() - b.min.x(), 12.8, 1e-9);
  EXPECT_LE(b.min.z(), 0.0);
  EXPECT_GE(b.max.z(), 2.5);
  EXPECT_TRUE(b.contains(Eigen::Vector3d(1.0, 2.0, 0.2)));
  EXPECT_DOUBLE_EQ(map.resolution(), 0.1);
}

TEST(LocalMap, FloorCeilingAndOutOfWindow) {
  LocalMap map;
  const Eigen::Vector3d inside(1.0, 1.0, 1.0);
  EXPECT_EQ(map.state(inside), CellState::Unknown);
  EXPECT_FALSE(map.is_occupied_inflated(inside));
  EXPECT_EQ(map.state(Eigen::Vector3d(1.0, 1.0, -0.01)), CellState::Occupied);
  EXPECT_EQ(map.state(Eigen::Vector3d(1.0, 1.0, 2.51)), CellState::Occupied);
  EXPECT_TRUE(map.is_occupied_inflated(Eigen::Vector3d(1.0, 1.0, -0.01)));
  EXPECT_TRUE(map.is_occupied_inflated(Eigen::Vector3d(1.0, 1.0, 2.51)));
  // Far outside the window: Unknown, but floor and ceiling still hold.
  EXPECT_EQ(map.state(Eigen::Vector3d(100.0, 0.0, 1.0)), CellState::Unknown);
  EXPECT_FALSE(map.is_occupied_inflated(Eigen::Vector3d(100.0, 0.0, 1.0)));
  EXPECT_EQ(map.state(Eigen::Vector3d(100.0, 0.0, -5.0)), CellState::Occupied);
  EXPECT_EQ(map.state(Eigen::Vector3d(100.0, 0.0, 50.0)), CellState::Occupied);
  EXPECT_FALSE(map.set_cell(Eigen::Vector3d(100.0, 0.0, 1.0), CellState::Occupied));
  EXPECT_FALSE(map.is_known(inside));
  ASSERT_TRUE(map.set_cell(inside, CellState::Free));
  EXPECT_TRUE(map.is_known(inside));
  EXPECT_FALSE(map.is_occupied(inside));
}

TEST(LocalMap, NonFiniteQueries) {
  LocalMap map;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(map.state(Eigen::Vector3d(nan, 0, 1)), CellState::Unknown);
  EXPECT_FALSE(map.is_occupied_inflated(Eigen::Vector3d(nan, 0, 1)));
  EXPECT_EQ(map.state(Eigen::Vector3d(inf, 0, 1)), CellState::Unknown);
  EXPECT_FALSE(map.log_odds(Eigen::Vector3d(0, nan, 1)).has_value());
  EXPECT_THROW(map.ray_blocked(Eigen::Vector3d(nan, 0, 1), Eigen::Vector3d(1, 0, 1), false), Error);
  EXPECT_THROW(map.move_to(Eigen::Vector3d(nan, 0, 0)), Error);
}

TEST(LocalMap, InflationIsACubeOfRoundedRadius) {
  for (const double radius : {0.08, 0.1, 0.11}) {
    LocalMap map(test::small_options(radius));
    const int r = radius > 0.1 ? 2 : 1;
    const Eigen::Vector3d c(0.05, 0.05, 0.05);
    ASSERT_TRUE(map.set_cell(c, CellState::Occupied));
    for (int d = 0; d <= 3; ++d) {
      const Eigen::Vector3d dv(0.1 * d, 0.1 * d, 0.1 * d);
      EXPECT_EQ(map.is_occupied_inflated(c + dv), d <= r) << radius << " " << d;
      EXPECT_EQ(map.is_occupied_inflated(c - Eigen::Vector3d(0.1 * d, 0, 0)), d <= r) << radius << " " << d;
    }
    EXPECT_FALSE(map.is_occupied(c + Eigen::Vector3d(0.1, 0, 0)));
    ASSERT_TRUE(map.set_cell(c, CellState::Free));
    EXPECT_FALSE(map.is_occupied_inflated(c));
    EXPECT_FALSE(map.is_occupied_inflated(c + Eigen::Vector3d(0.1, 0, 0)));
  }
}

TEST(LocalMap, InflationMatchesNaiveReference) {
  const std::uint32_t seed = test::test_seed();
  SCOPED_TRACE(testing::Message() << "HENAV_TEST_SEED=" << seed);
  std::mt19937 rng(seed);
  LocalMap map(test::small_options(0.15));
  const Eigen::Vector3i dims = map.dims();
  const Eigen::Vector3i lo = map.cell_index(map.bounds().min + Eigen::Vector3d::Constant(0.05));
  std::map<test::Key, CellState> ref;
  std::uniform_int_distribution<int> ux(0, dims.x() - 1), uy(0, dims.y() - 1), uz(0, dims.z() - 1), us(0, 2);
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3i g = lo + Eigen::Vector3i(ux(rng), uy(rng), uz(rng));
    const auto s = static_cast<CellState>(us(rng));
    ASSERT_TRUE(map.set_cell(map.cell_centre(g), s));
    if (s == CellState::Unknown)
      ref.erase(key(g));
    else
      ref[key(g)] = s;
  }
  for (int x = 0; x < dims.x(); ++x)
    for (int y = 0; y < dims.y(); ++y)
      for (int z = 0; z < dims.z(); ++z) {
        const Eigen::Vector3i g = lo + Eigen::Vector3i(x, y, z);
        const Eigen::Vector3d c = map.cell_centre(g);
        auto it = ref.find(key(g));
        ASSERT_EQ(map.state(c), it == ref.end() ? CellState::Unknown : it->second);
        ASSERT_EQ(map.is_occupied_inflated(c), naive_inflated(ref, g, 2)) << x << " " << y << " " << z;
      }
}

TEST(LocalMap, RayBlockedFindsFirstOccupiedCell) {
  LocalMap map;
  const Eigen::Vector3d cell(1.05, 0.05, 1.05);
  ASSERT_TRUE(map.set_cell(cell, CellState::Occupied));
  Eigen::Vector3d hit;
  EXPECT_TRUE(map.ray_blocked(Eigen::Vector3d(0.0, 0.05, 1.05), Eigen::Vector3d(2.0, 0.05, 1.05), false,
                              Predictions::Include, &hit));
  EXPECT_TRUE(hit.isApprox(cell, 1e-9));
  // Two cells to the side: free raw, free inflated (1 cell).
  EXPECT_FALSE(map.ray_blocked(Eigen::Vector3d(0.0, 0.25, 1.05), Eigen::Vector3d(2.0, 0.25, 1.05), false));
  EXPECT_FALSE(map.ray_blocked(Eigen::Vector3d(0.0, 0.25, 1.05), Eigen::Vector3d(2.0, 0.25, 1.05), true));
  // One cell to the side: free raw, blocked inflated, hit in the inflated ring.
  EXPECT_FALSE(map.ray_blocked(Eigen::Vector3d(0.0, 0.15, 1.05), Eigen::Vector3d(2.0, 0.15, 1.05), false));
  EXPECT_TRUE(map.ray_blocked(Eigen::Vector3d(0.0, 0.15, 1.05), Eigen::Vector3d(2.0, 0.15, 1.05), true,
                              Predictions::Include, &hit));
  EXPECT_TRUE(hit.isApprox(Eigen::Vector3d(0.95, 0.15, 1.05), 1e-9));
  // Stops short of the cell.
  EXPECT_FALSE(map.ray_blocked(Eigen::Vector3d(0.0, 0.05, 1.05), Eigen::Vector3d(0.99, 0.05, 1.05), false));
  // Into the floor and through the ceiling, also outside the window.
  EXPECT_TRUE(map.ray_blocked(Eigen::Vector3d(3, 3, 0.5), Eigen::Vector3d(3, 3, -0.5), false));
  EXPECT_TRUE(map.ray_blocked(Eigen::Vector3d(30, 3, 2.0), Eigen::Vector3d(31, 3, 3.0), false));
  EXPECT_FALSE(map.ray_blocked(Eigen::Vector3d(30, 3, 1.0), Eigen::Vector3d(40, 3, 1.0), true));
  // A point segment.
  EXPECT_TRUE(map.ray_blocked(cell, cell, false));
}

TEST(LocalMap, RayBlockedMatchesDenseSampling) {
  const std::uint32_t seed = test::test_seed();
  SCOPED_TRACE(testing::Message() << "HENAV_TEST_SEED=" << seed);
  std::mt19937 rng(seed + 1);
  LocalMap map(test::small_options(0.0));
  const Aabb b = map.bounds();
  std::uniform_real_distribution<double> ux(b.min.x(), b.max.x()), uy(b.min.y(), b.max.y()),
      uz(b.min.z(), b.max.z());
  for (int i = 0; i < 400; ++i) map.set_cell(Eigen::Vector3d(ux(rng), uy(rng), uz(rng)), CellState::Occupied);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d a(ux(rng), uy(rng), uz(rng)), c(ux(rng), uy(rng), uz(rng));
    bool sampled = false;
    const int steps = 20000;
    for (int s = 0; s <= steps && !sampled; ++s) sampled = map.is_occupied(a + (c - a) * (double(s) / steps));
    Eigen::Vector3d hit;
    const bool dda = map.ray_blocked(a, c, false, Predictions::Include, &hit);
    if (sampled) {
      ASSERT_TRUE(dda) << i;
    }
    if (dda) {
      // The hit cell touches the segment.
      const Eigen::Vector3d d = c - a;
      const double t = std::clamp((hit - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
      EXPECT_LE((a + t * d - hit).norm(), 0.5 * std::sqrt(3.0) * map.resolution() + 1e-9);
    }
  }
}

}  // namespace
}  // namespace henav::map
