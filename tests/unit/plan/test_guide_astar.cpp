// GuideAStar: paths, the HE-Nav bug fixes (metric aerial test, parameters loaded), automatic
// pool sizing, termination and start/end push-out.
#include <gtest/gtest.h>

#include <cmath>

#include "backend_test_util.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/guide_astar.hpp"

namespace henav::plan {
namespace {

class GuideAStarTest : public ::testing::Test {
 protected:
  GuideAStarTest() : map_(test::test_map_options()) { test::fill_free(map_); }

  void expect_valid_path(const GuideAStarResult& r, const Eigen::Vector3d& s, const Eigen::Vector3d& e,
                         double step = 0.1) {
    ASSERT_EQ(r.status, GuideAStarStatus::Found);
    ASSERT_GE(r.path.size(), 2u);
    EXPECT_LT((r.path.front() - s).norm(), 1e-9);
    EXPECT_LT((r.path.back() - e).norm(), 1e-9);
    for (std::size_t k = 0; k < r.path.size(); ++k) {
      EXPECT_FALSE(map_.is_occupied_inflated(r.path[k])) << "node " << k;
      if (k > 0) {
        EXPECT_LE((r.path[k] - r.path[k - 1]).norm(), std::sqrt(3.0) * step + 1e-9);
      }
    }
  }

  // These searches take tens of ms; on a starved machine (a full ctest beside a campaign) they
  // passed EGO's 0.2 s wall-clock limit and ended as Timeout. The path is what they test.
  static GuideAStarParams unhurried() {
    GuideAStarParams p;
    p.max_time = 10.0;
    return p;
  }

  map::LocalMap map_;
};

TEST_F(GuideAStarTest, FindsPathAroundAWall) {
  test::add_box(map_, {-0.2, -2.0, 0.0}, {0.2, 2.0, 2.5});  // floor-to-ceiling wall, gap at |y| > 2
  GuideAStar astar(unhurried());
  const Eigen::Vector3d s(-1.5, 0.0, 1.0), e(1.5, 0.0, 1.0);
  const GuideAStarResult& r = astar.search(s, e, map_, Termination::never());
  expect_valid_path(r, s, e);
  EXPECT_GT(r.expansions, 0u);
  // Goes round an end of the wall.
  double max_abs_y = 0.0;
  for (const auto& p : r.path) max_abs_y = std::max(max_abs_y, std::fabs(p.y()));
  EXPECT_GT(max_abs_y, 2.0);
}

TEST_F(GuideAStarTest, AerialTestUsesMetricZ) {
  // HE-Nav compared the z POOL INDEX (~50) with 0.1 m, so every node was "flying". A path along
  // the floor must get no penalty; a path at 1 m gets it on every step.
  GuideAStarParams p;
  p.aerial_penalty = 2.0;
  GuideAStar astar(p);
  const Eigen::Vector3d s(-1.0, 0.0, 0.1), e(1.0, 0.0, 0.1);
  const GuideAStarResult& r = astar.search(s, e, map_, Termination::never());
  expect_valid_path(r, s, e);
  EXPECT_EQ(r.aerial_steps, 0);
  EXPECT_NEAR(r.cost, 20.0, 1e-4);  // 20 straight steps, no penalty
  for (const auto& q : r.path) EXPECT_NEAR(q.z(), 0.1, 1e-9);

  // Between two aerial points the penalised path dips towards the floor; without a penalty it
  // stays straight and every step counts as aerial.
  const Eigen::Vector3d sa(-1.0, 0.0, 1.0), ea(1.0, 0.0, 1.0);
  const GuideAStarResult& ra = astar.search(sa, ea, map_, Termination::never());
  ASSERT_EQ(ra.status, GuideAStarStatus::Found);
  EXPECT_LT(ra.aerial_steps, 20);
  double lowest = 10.0;
  for (const auto& q : ra.path) lowest = std::min(lowest, q.z());
  EXPECT_LE(lowest, 0.2 + 1e-9);
  GuideAStarParams none;
  none.aerial_penalty = 0.0;
  GuideAStar plain(none);
  const GuideAStarResult& rp = plain.search(sa, ea, map_, Termination::never());
  EXPECT_EQ(rp.aerial_steps, 20);
  EXPECT_NEAR(rp.cost, 20.0, 1e-4);
  EXPECT_TRUE(astar.is_aerial(0.21));
  EXPECT_FALSE(astar.is_aerial(0.2));
}

TEST_F(GuideAStarTest, ParametersAreLoadedAndSelectTheMode) {
  // HE-Nav never called setParam(): the penalty was uninitialised. Here it comes from Params and
  // changes the path: a low wall is flown over without penalty and driven around with it.
  test::add_box(map_, {-0.1, -1.0, 0.0}, {0.1, 1.0, 0.3});
  const Eigen::Vector3d s(-1.0, 0.0, 0.1), e(1.0, 0.0, 0.1);
  GuideAStarParams free_air;
  free_air.aerial_penalty = 0.0;
  GuideAStar over(free_air);
  EXPECT_EQ(over.params().aerial_penalty, 0.0);
  const GuideAStarResult& ro = over.search(s, e, map_, Termination::never());
  expect_valid_path(ro, s, e);
  EXPECT_GT(ro.aerial_steps, 0);

  GuideAStarParams costly;
  costly.aerial_penalty = 7.0;
  GuideAStar around(costly);
  EXPECT_EQ(around.params().aerial_penalty, 7.0);
  const GuideAStarResult& ra = around.search(s, e, map_, Termination::never());
  expect_valid_path(ra, s, e);
  EXPECT_EQ(ra.aerial_steps, 0);
}

TEST_F(GuideAStarTest, PoolIsSizedToTheProblem) {
  // 15.6 m apart: outside EGO's fixed 10 m pool cube ("Ran out of pool", ego-planner-swarm#89).
  GuideAStar astar(unhurried());
  const Eigen::Vector3d s(-5.5, -5.5, 1.0), e(5.5, 5.5, 1.0);
  const GuideAStarResult& r = astar.search(s, e, map_, Termination::never());
  expect_valid_path(r, s, e);
  EXPECT_GT(r.pool_nodes, 0u);
  // A tiny max_nodes is reported, not a crash.
  GuideAStarParams p;
  p.max_nodes = 1000;
  GuideAStar small(p);
  EXPECT_EQ(small.search(s, e, map_, Termination::never()).status, GuideAStarStatus::BoxTooLarge);
}

TEST_F(GuideAStarTest, HonoursTermination) {
  GuideAStar astar;
  const Eigen::Vector3d s(-4.0, 0.0, 1.0), e(4.0, 0.0, 1.0);
  test::add_box(map_, {-0.2, -6.0, 0.0}, {0.2, 6.0, 2.5});  // no way through: a long search
  EXPECT_EQ(astar.search(s, e, map_, Termination::after(0.0)).status, GuideAStarStatus::Timeout);
  std::atomic<bool> cancel{true};
  EXPECT_EQ(astar.search(s, e, map_, Termination::never(&cancel)).status, GuideAStarStatus::Cancelled);
}

TEST_F(GuideAStarTest, NoPathWhenEnclosed) {
  // A closed shell around the end point.
  test::add_box(map_, {0.5, -1.0, 0.0}, {2.5, 1.0, 2.5});
  map::LocalMap& m = map_;
  for (double z = 0.55; z < 1.5; z += 0.1)
    for (double y = -0.45; y < 0.5; y += 0.1)
      for (double x = 1.05; x < 2.0; x += 0.1) m.set_cell({x, y, z}, map::CellState::Free);
  GuideAStarParams p;
  p.max_time = 60.0;  // exhausting the whole window (after the margin retries) takes a while
  GuideAStar astar(p);
  const GuideAStarResult& r = astar.search({-1.0, 0.0, 1.0}, {1.5, 0.0, 1.0}, map_, Termination::never());
  EXPECT_EQ(r.status, GuideAStarStatus::NoPath);
  EXPECT_GT(r.expansions, 10000u);
}

TEST_F(GuideAStarTest, ExpansionCapEndsTheSearchAtTheCap) {
  // The enclosed end of NoPathWhenEnclosed: over 10 000 expansions uncapped.
  test::add_box(map_, {0.5, -1.0, 0.0}, {2.5, 1.0, 2.5});
  for (double z = 0.55; z < 1.5; z += 0.1)
    for (double y = -0.45; y < 0.5; y += 0.1)
      for (double x = 1.05; x < 2.0; x += 0.1) map_.set_cell({x, y, z}, map::CellState::Free);
  GuideAStar astar;
  const GuideAStarResult& r = astar.search({-1.0, 0.0, 1.0}, {1.5, 0.0, 1.0}, map_, Termination::never(), 500);
  EXPECT_EQ(r.status, GuideAStarStatus::BudgetSpent);
  EXPECT_EQ(r.expansions, 500u);
  EXPECT_TRUE(r.path.empty());
  EXPECT_EQ(to_string(GuideAStarStatus::BudgetSpent), "BudgetSpent");
  // A cap the search does not reach changes nothing.
  const Eigen::Vector3d s(-1.5, -1.0, 1.0), e(-1.5, 1.0, 1.0);
  const std::size_t free_expansions = astar.search(s, e, map_, Termination::never()).expansions;
  const GuideAStarResult& capped = astar.search(s, e, map_, Termination::never(), free_expansions + 1);
  expect_valid_path(capped, s, e);
  EXPECT_EQ(capped.expansions, free_expansions);
}

TEST_F(GuideAStarTest, BlockedStartAndEndArePushedOutAlongTheSegment) {
  test::add_box(map_, {-1.3, -0.5, 0.0}, {-0.7, 0.5, 2.5});
  test::add_box(map_, {0.7, -0.5, 0.0}, {1.3, 0.5, 2.5});
  GuideAStar astar;
  const Eigen::Vector3d s(-1.0, 0.0, 1.0), e(1.0, 0.0, 1.0);
  const GuideAStarResult& r = astar.search(s, e, map_, Termination::never());
  ASSERT_EQ(r.status, GuideAStarStatus::Found);
  // EGO pushes the start away from the end and the end away from the start.
  EXPECT_LT(r.start.x(), -1.3);
  EXPECT_GT(r.end.x(), 1.3);
  EXPECT_NEAR(r.start.y(), 0.0, 1e-9);
  EXPECT_FALSE(map_.is_occupied_inflated(r.start));
  EXPECT_FALSE(map_.is_occupied_inflated(r.end));
}

TEST(GuideAStar, RejectsBadParamsAndInput) {
  GuideAStarParams p;
  p.step = 0.0;
  EXPECT_FALSE(p.validate());
  EXPECT_THROW(GuideAStar{p}, Error);
  map::LocalMap m(test::test_map_options({3.2, 3.2, 3.2}));
  GuideAStar astar;
  EXPECT_EQ(astar.search({std::nan(""), 0, 1}, {1, 0, 1}, m, Termination::never()).status,
            GuideAStarStatus::InvalidInput);
  EXPECT_EQ(to_string(GuideAStarStatus::NoPath), "NoPath");
}

}  // namespace
}  // namespace henav::plan
