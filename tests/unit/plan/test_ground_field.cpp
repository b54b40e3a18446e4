// detail::GroundDistanceField (the front end's driving-distance and flight bounds) on box worlds
// and seeded corridors, and its effect on HybridAStar searches.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "henav/plan/detail/ground_field.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/sim/world_gen.hpp"
#include "plan_test_util.hpp"

namespace henav::plan {
namespace {

using test::BoxSpec;
using V3 = Eigen::Vector3d;

constexpr double kGround = 0.1;  // body centre on the floor for the default body
const Aabb kRegion{V3(-1.0, -3.0, 0.0), V3(8.0, 3.0, 2.6)};

// The search's body clearance for the default body (HybridAStar's configuration, rules off).
detail::BodyClearanceConfig search_config() {
  detail::BodyClearanceConfig c;
  c.reach = detail::body_reach(RobotBody{}, HybridAStarParams{}.body_margin);
  c.ground_z = kGround;
  return c;
}

struct Field {
  sim::World world;
  std::unique_ptr<test::GridMap> grid;
  detail::BodyClearance search, shrunk;
  detail::GroundDistanceField field;

  Field(const std::vector<BoxSpec>& boxes, const V3& goal, const Aabb& region = kRegion)
      : Field(test::box_world(boxes, region), goal, region) {}
  Field(sim::World w, const V3& goal, const Aabb& region) : world(std::move(w)) {
    grid = test::grid_from_world(world, region);
    search.reset(*grid, search_config());
    shrunk.reset(*grid, detail::GroundDistanceField::config_for(search_config(), grid->resolution()));
    field.build(shrunk, grid->bounds(), grid->resolution(), kGround, goal);
  }
};

// From (0, 0) to (6, 0) on the floor, heading +x.
PlanningProblem floor_problem(const map::OccupancyQuery& m) {
  PlanningProblem p;
  p.start.p = V3(0, 0, kGround);
  p.start.yaw = 0.0;
  p.goal.p = V3(6, 0, kGround);
  p.map = &m;
  return p;
}

TEST(GroundDistanceField, OpenFloorBoundsTheStraightLine) {
  const V3 goal(6.0, 0.0, kGround);
  Field f({}, goal);
  ASSERT_TRUE(f.field.built());
  for (const V3& p : {V3(0, 0, kGround), V3(0.5, -2.0, kGround), V3(7.0, 2.0, kGround), V3(6.0, 0.0, kGround)}) {
    const double straight = (p - goal).head<2>().norm();
    const double d = f.field.distance(p);
    EXPECT_LE(d, straight) << p.transpose();                       // a lower bound
    EXPECT_GE(d, straight / 1.0824 - 0.35) << p.transpose();         // and not a loose one
    EXPECT_DOUBLE_EQ(f.field.flight_distance(p), 0.0) << p.transpose();  // all one component
  }
}

TEST(GroundDistanceField, WallWithAGapMeansADetour) {
  // Wall across x = 3 from y = -3 to 1.2; the gap is y in (1.2, 3).
  const V3 goal(6.0, -2.0, kGround);
  Field f({{V3(2.9, -3.0, 0.0), V3(3.1, 1.2, 1.0)}}, goal);
  const V3 p(0.0, -2.0, kGround);
  const double d = f.field.distance(p);
  // Around the wall's end with the body's half width (0.31 m) to spare: about
  // 2 * |(3, 1.2 + 0.31 + 2)| = 9.2 m; 6 m straight through the wall.
  const double around = 2.0 * std::hypot(3.0, 1.2 + 0.31 + 2.0);
  EXPECT_GT(d, 7.5);
  EXPECT_LE(d, around);
}

TEST(GroundDistanceField, FullWidthWallNeedsAFlight) {
  const V3 goal(6.0, 0.0, kGround);
  Field f({{V3(2.9, -3.0, 0.0), V3(3.1, 3.0, 1.0)}}, goal);
  const V3 behind(0.0, 0.5, kGround), beyond(5.0, 0.5, kGround);
  EXPECT_TRUE(std::isinf(f.field.distance(behind)));
  EXPECT_TRUE(std::isfinite(f.field.distance(beyond)));
  EXPECT_DOUBLE_EQ(f.field.flight_distance(beyond), 0.0);
  // The goal's side starts where the body clears the wall: x = 3.1 + 0.31 (less the cell the
  // bound gives away); the flight from x = 0 is at most that far and not much less.
  const double fly = f.field.flight_distance(behind);
  EXPECT_LE(fly, 3.1 + 0.311);
  EXPECT_GT(fly, 3.1 + 0.311 - 0.45);
  // In the air above the near side the same bound holds (it depends only on x, y).
  EXPECT_DOUBLE_EQ(f.field.flight_distance(V3(0.0, 0.5, 1.5)), fly);
}

// A goal whose own cell is blocked gives no cell to start from: no field, rather than every
// node "cut off" (which would make every ground heuristic infinite).
TEST(GroundDistanceField, BlockedGoalCellBuildsNothing) {
  const V3 goal(3.0, 0.0, kGround);
  Field f({{V3(2.5, -0.5, 0.0), V3(3.5, 0.5, 1.0)}}, goal);
  EXPECT_FALSE(f.field.built());
  EXPECT_DOUBLE_EQ(f.field.distance(V3(0, 0, kGround)), 0.0);
  EXPECT_DOUBLE_EQ(f.field.flight_distance(V3(0, 0, kGround)), 0.0);
}

TEST(GroundDistanceField, GoalOutsideTheBoundsIsReachedThroughTheEdge) {
  const V3 goal(20.0, 0.0, kGround);
  Field f({}, goal);
  const V3 p(0.0, 1.0, kGround);
  const double straight = (p - goal).head<2>().norm();
  const double d = f.field.distance(p);
  EXPECT_LE(d, straight);
  EXPECT_GE(d, straight / 1.0824 - 0.35);
}

// Wherever the search's body fits, the field has a free cell: neighbouring free positions are
// both reached or both not, and their bounds differ by about their distance.
TEST(GroundDistanceField, NeverBlocksWhereTheBodyFits) {
  const std::uint64_t seed = test::test_seed();
  SCOPED_TRACE("HENAV_TEST_SEED=" + std::to_string(seed));
  const Aabb region{V3(-8.0, -5.0, 0.0), V3(8.0, 5.0, 2.6)};
  for (std::uint64_t s = 0; s < 2; ++s) {
    const sim::World w = sim::generate_world(s == 0 ? sim::WorldKind::Corridor : sim::WorldKind::Room, seed + s);
    Field f(w, V3(7.0, 0.0, kGround), region);
    std::mt19937 rng(static_cast<std::uint32_t>(seed + s));
    std::uniform_real_distribution<double> ux(-7.5, 7.5), uy(-4.5, 4.5), ua(0.0, 2.0 * M_PI);
    int pairs = 0;
    for (int k = 0; k < 20000 && pairs < 2000; ++k) {
      const V3 p(ux(rng), uy(rng), kGround);
      const double a = ua(rng);
      const V3 q = p + 0.07 * V3(std::cos(a), std::sin(a), 0.0);
      if (!f.search.free(p) || !f.search.free(q)) continue;
      ++pairs;
      const double dp = f.field.distance(p), dq = f.field.distance(q);
      ASSERT_EQ(std::isinf(dp), std::isinf(dq)) << p.transpose() << " / " << q.transpose();
      if (std::isfinite(dp)) {
        EXPECT_LE(std::abs(dp - dq), 0.07 + 0.2 + 1e-9) << p.transpose();
      }
    }
    EXPECT_GT(pairs, 500);
  }
}

TEST(GroundDistanceField, HybridAStarFliesTheWallWithFewerExpansions) {
  // A full-width 1 m wall: every ground route is blocked, the search must take off. Without the
  // bound it first drives around the near side.
  const sim::World w = test::box_world({{V3(2.9, -3.0, 0.0), V3(3.1, 3.0, 1.0)}}, kRegion);
  const auto grid = test::grid_from_world(w, kRegion);
  const PlanningProblem p = floor_problem(*grid);
  HybridAStarParams with;
  with.ground_field_expansions = 0;
  HybridAStarParams without = with;
  without.ground_distance_heuristic = false;
  const SearchResult a = HybridAStar(with).search(p), b = HybridAStar(without).search(p);
  ASSERT_EQ(a.status, PlanStatus::Success) << a.message;
  ASSERT_EQ(b.status, PlanStatus::Success) << b.message;
  EXPECT_GT(a.stats.ground_field_ms, 0.0);
  EXPECT_DOUBLE_EQ(b.stats.ground_field_ms, 0.0);
  EXPECT_LT(a.stats.expansions, b.stats.expansions);
  const test::PathReport rep = test::check_path(a, w, p.body, with, 0.01);
  EXPECT_TRUE(rep.collision_free);
}

// A search that ends before ground_field_expansions never builds the field, and finds the same
// path as one without it.
TEST(GroundDistanceField, EasySearchesDoNotBuildIt) {
  const sim::World w = test::box_world({}, kRegion);
  const auto grid = test::grid_from_world(w, kRegion);
  const PlanningProblem p = floor_problem(*grid);
  HybridAStarParams off;
  off.ground_distance_heuristic = false;
  const SearchResult a = HybridAStar().search(p), b = HybridAStar(off).search(p);
  ASSERT_EQ(a.status, PlanStatus::Success) << a.message;
  EXPECT_LT(a.stats.expansions, HybridAStarParams{}.ground_field_expansions);
  EXPECT_DOUBLE_EQ(a.stats.ground_field_ms, 0.0);
  EXPECT_EQ(a.stats.expansions, b.stats.expansions);
  EXPECT_DOUBLE_EQ(a.stats.best_cost, b.stats.best_cost);
}

}  // namespace
}  // namespace henav::plan
