#include <gtest/gtest.h>

#include <map>
#include <random>

#include "henav/map/local_map.hpp"
#include "map_test_util.hpp"

namespace henav::map {
namespace {

using test::Key;
using test::key;

// Reference: a sparse map of known cells, cropped to the window after every move.
struct Reference {
  std::map<Key, CellState> cells;
  void crop(const LocalMap& map) {
    for (auto it = cells.begin(); it != cells.end();) {
      const Eigen::Vector3i g(std::get<0>(it->first), std::get<1>(it->first), std::get<2>(it->first));
      it = map.in_window(g) ? std::next(it) : cells.erase(it);
    }
  }
};

void fill_random(LocalMap& map, Reference& ref, std::mt19937& rng, int count) {
  const Eigen::Vector3i dims = map.dims();
  const Eigen::Vector3i lo = map.cell_index(map.bounds().min + Eigen::Vector3d::Constant(0.05));
  std::uniform_int_distribution<int> ux(0, dims.x() - 1), uy(0, dims.y() - 1), uz(0, dims.z() - 1), us(1, 2);
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3i g = lo + Eigen::Vector3i(ux(rng), uy(rng), uz(rng));
    const auto s = static_cast<CellState>(us(rng));
    ASSERT_TRUE(map.set_cell(map.cell_centre(g), s));
    ref.cells[key(g)] = s;
  }
}

// Every cell of a box a little larger than the window, raw and inflated.
void expect_matches(const LocalMap& map, const Reference& ref, int r) {
  const Eigen::Vector3i dims = map.dims();
  const Eigen::Vector3i lo = map.cell_index(map.bounds().min + Eigen::Vector3d::Constant(0.05));
  for (int x = -2; x < dims.x() + 2; ++x)
    for (int y = -2; y < dims.y() + 2; ++y)
      for (int z = -2; z < dims.z() + 2; ++z) {
        const Eigen::Vector3i g = lo + Eigen::Vector3i(x, y, z);
        const Eigen::Vector3d c = map.cell_centre(g);
        auto it = ref.cells.find(key(g));
        ASSERT_EQ(map.state(c), it == ref.cells.end() ? CellState::Unknown : it->second)
            << g.transpose();
        ASSERT_EQ(map.is_occupied_inflated(c), map.in_window(g) && test::naive_inflated(ref.cells, g, r))
            << g.transpose();
      }
}

TEST(MapWindow, MoveAwayAndBackKeepsCellsThatStayed) {
  const std::uint32_t seed = test::test_seed();
  SCOPED_TRACE(testing::Message() << "HENAV_TEST_SEED=" << seed);
  std::mt19937 rng(seed);
  LocalMap map(test::small_options(0.1));
  Reference ref;
  fill_random(map, ref, rng, 4000);
  expect_matches(map, ref, 1);

  map.move_to(Eigen::Vector3d(0.73, -0.41, 0.25));
  ref.crop(map);
  expect_matches(map, ref, 1);
  map.move_to(Eigen::Vector3d::Zero());
  ref.crop(map);  // cells that left are gone for good
  expect_matches(map, ref, 1);
  EXPECT_LT(ref.cells.size(), 4000u);
}

TEST(MapWindow, RandomMovesAndEditsMatchReference) {
  const std::uint32_t seed = test::test_seed();
  SCOPED_TRACE(testing::Message() << "HENAV_TEST_SEED=" << seed);
  std::mt19937 rng(seed + 7);
  LocalMap map(test::small_options(0.2));
  Reference ref;
  std::uniform_real_distribution<double> step(-0.6, 0.6);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int round = 0; round < 12; ++round) {
    fill_random(map, ref, rng, 500);
    centre += Eigen::Vector3d(step(rng), step(rng), 0.5 * step(rng));
    if (round == 6) centre.x() += 2.5;  // a big jump on one axis
    map.move_to(centre);
    ref.crop(map);
    expect_matches(map, ref, 2);
  }
}

TEST(MapWindow, ShiftByOneCellEachWay) {
  for (int axis = 0; axis < 3; ++axis)
    for (const double dir : {1.0, -1.0}) {
      LocalMap map(test::small_options(0.1));
      Reference ref;
      std::mt19937 rng(axis * 2 + (dir > 0));
      fill_random(map, ref, rng, 3000);
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      c[axis] = 0.1 * dir;
      map.move_to(c);
      ref.crop(map);
      expect_matches(map, ref, 1);
    }
}

TEST(MapWindow, JumpFartherThanTheWindowClearsEverything) {
  LocalMap map(test::small_options());
  ASSERT_TRUE(map.set_cell(Eigen::Vector3d(0.05, 0.05, 0.05), CellState::Occupied));
  map.move_to(Eigen::Vector3d(100.0, 0.0, 0.0));
  map.move_to(Eigen::Vector3d::Zero());
  EXPECT_EQ(map.state(Eigen::Vector3d(0.05, 0.05, 0.05)), CellState::Unknown);
  EXPECT_FALSE(map.is_occupied_inflated(Eigen::Vector3d(0.15, 0.05, 0.05)));
}

TEST(MapWindow, WindowFollowsByWholeCells) {
  LocalMap map;  // follow_z = false
  const Aabb before = map.bounds();
  map.move_to(Eigen::Vector3d(0.26, -0.04, 1.7));
  const Aabb after = map.bounds();
  EXPECT_NEAR(after.min.x() - before.min.x(), 0.2, 1e-9);
  EXPECT_NEAR(after.min.y() - before.min.y(), -0.1, 1e-9);
  EXPECT_DOUBLE_EQ(after.min.z(), before.min.z());
}

TEST(MapWindow, PredictionsLeaveWithTheWindow) {
  LocalMap map(test::small_options());
  const Eigen::Vector3d p(-1.55, 0.05, 0.05);
  map.insert_predictions({p}, 0.0);
  EXPECT_EQ(map.prediction_count(), 1u);
  map.move_to(Eigen::Vector3d(1.0, 0.0, 0.0));
  EXPECT_EQ(map.prediction_count(), 0u);
  map.move_to(Eigen::Vector3d::Zero());
  EXPECT_EQ(map.state(p), CellState::Unknown);
  EXPECT_FALSE(map.is_occupied_inflated(p + Eigen::Vector3d(0.1, 0, 0)));
  EXPECT_EQ(map.expire_predictions(100.0), 0u);
}

}  // namespace
}  // namespace henav::map
