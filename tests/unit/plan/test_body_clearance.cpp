// detail::BodyClearance (the body-fits-here test shared by the front end and the back end) against
// a brute-force reference on seeded worlds, BodySpaceMap, and the lazy collision checking of the
// hybrid A* against the eager one.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "henav/plan/detail/body_clearance.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/plan/trajectory.hpp"
#include "henav/sim/world_gen.hpp"
#include "agp_test_util.hpp"

namespace henav::plan {
namespace {

using V3 = Eigen::Vector3d;

// Reference: every cell meeting p +- reach (z from the floor cell) asked one by one for its raw
// state (the inflated queries of BodyClearance only cover these cells with fewer calls), centre
// below ground_z blocked.
bool reference_free(const test::GridMap& g, const detail::BodyClearanceConfig& c, const V3& p) {
  if (p.z() < c.ground_z - 1e-6) return false;
  const double res = g.resolution();
  const Aabb b = g.bounds();
  // Centre cell within [cell of min, cell of max] (the max corner's cell included).
  for (int a = 0; a < 3; ++a) {
    const auto cell = [res](double v) { return static_cast<int>(std::floor(v / res + 1e-6)); };
    if (c.outside_is_blocked && (cell(p[a]) < cell(b.min[a]) || cell(p[a]) > cell(b.max[a]))) return false;
  }
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = static_cast<int>(std::floor((p[a] - c.reach[a]) / res - 1e-9));
    hi[a] = static_cast<int>(std::floor((p[a] + c.reach[a]) / res + 1e-9));
  }
  lo[2] = std::max(lo[2], static_cast<int>(std::floor(c.floor_height / res + 1e-6)));
  hi[2] = std::max(hi[2], lo[2]);
  for (int z = lo[2]; z <= hi[2]; ++z)
    for (int y = lo[1]; y <= hi[1]; ++y)
      for (int x = lo[0]; x <= hi[0]; ++x)
        if (g.state(V3((x + 0.5) * res, (y + 0.5) * res, (z + 0.5) * res)) == map::CellState::Occupied) return false;
  return true;
}

TEST(BodyClearance, MatchesBruteForceOnSeededWorlds) {
  const std::uint64_t seed = test::test_seed();
  SCOPED_TRACE("HENAV_TEST_SEED=" + std::to_string(seed));
  for (std::uint64_t s = 0; s < 3; ++s) {
    const sim::World w = sim::generate_world(s % 2 == 0 ? sim::WorldKind::Room : sim::WorldKind::Corridor, seed + s);
    const Aabb region{V3(-6.0, -4.0, 0.0), V3(6.0, 4.0, 2.6)};
    const auto grid = test::grid_from_world(w, region);
    detail::BodyClearanceConfig c;
    c.reach = detail::body_reach(RobotBody{}, 0.02);
    c.ground_z = 0.1;
    detail::BodyClearance bc;
    bc.reset(*grid, c);
    std::mt19937 rng(static_cast<std::uint32_t>(seed + s));
    // z below 2.2: the box stays under the ceiling (above it only inflated queries that land
    // there see the ceiling rule, as in the front end).
    std::uniform_real_distribution<double> ux(-6.5, 6.5), uy(-4.5, 4.5), uz(0.05, 2.2);
    int blocked = 0, free = 0;
    for (int i = 0; i < 4000; ++i) {
      // Half the points on the floor layer, some exactly on cell boundaries.
      V3 p(ux(rng), uy(rng), i % 2 == 0 ? 0.1 : uz(rng));
      if (i % 7 == 0) p.x() = std::round(p.x() * 10.0) / 10.0;
      const bool ref = reference_free(*grid, c, p);
      ASSERT_EQ(bc.free(p), ref) << "p = " << p.transpose();
      ASSERT_EQ(bc.free(p), ref) << "cached, p = " << p.transpose();
      ASSERT_EQ(bc.free_uncached(p), ref) << "uncached, p = " << p.transpose();
      (ref ? free : blocked)++;
    }
    EXPECT_GT(free, 200);
    EXPECT_GT(blocked, 200);
    EXPECT_LT(bc.evaluations(), bc.lookups());  // the cache answered some
  }
}

// Unknown blobs; Unknown blocks only for cells whose centres lie in unknown_box and outside
// unknown_exempt (the hybrid A*'s rule for unseen space near the start).
TEST(BodyClearance, UnknownBlocksOnlyInsideTheBoxAndOutsideTheExemption) {
  const std::uint64_t seed = test::test_seed();
  SCOPED_TRACE("HENAV_TEST_SEED=" + std::to_string(seed));
  const sim::World w = sim::generate_world(sim::WorldKind::Room, seed);
  const Aabb region{V3(-6.0, -4.0, 0.0), V3(6.0, 4.0, 2.6)};
  const auto grid = test::grid_from_world(w, region);
  std::mt19937 rng(static_cast<std::uint32_t>(seed));
  std::uniform_real_distribution<double> bx(-6.0, 5.0), by(-4.0, 3.0), bz(0.0, 2.0), bs(0.2, 1.0);
  for (int i = 0; i < 25; ++i) {
    const V3 lo(bx(rng), by(rng), bz(rng));
    grid->fill_box(lo, lo + V3(bs(rng), bs(rng), bs(rng)), map::CellState::Unknown);
  }
  grid->finalize();  // the inflation of what is left occupied
  detail::BodyClearanceConfig c;
  c.reach = detail::body_reach(RobotBody{}, 0.02);
  c.ground_z = 0.1;
  c.unknown_box = {V3(-2.0, -1.5, 0.3), V3(2.0, 1.5, std::numeric_limits<double>::infinity())};
  c.unknown_exempt = {V3(-0.4, -0.4, 0.0), V3(0.4, 0.4, 1.0)};
  detail::BodyClearance bc;
  bc.reset(*grid, c);
  const double res = grid->resolution();
  auto reference = [&](const V3& p) {
    if (!reference_free(*grid, c, p)) return false;
    for (int z = static_cast<int>(std::floor((p.z() - c.reach.z()) / res - 1e-9));
         z <= static_cast<int>(std::floor((p.z() + c.reach.z()) / res + 1e-9)); ++z)
      for (int y = static_cast<int>(std::floor((p.y() - c.reach.y()) / res - 1e-9));
           y <= static_cast<int>(std::floor((p.y() + c.reach.y()) / res + 1e-9)); ++y)
        for (int x = static_cast<int>(std::floor((p.x() - c.reach.x()) / res - 1e-9));
             x <= static_cast<int>(std::floor((p.x() + c.reach.x()) / res + 1e-9)); ++x) {
          const V3 q((x + 0.5) * res, (y + 0.5) * res, (z + 0.5) * res);
          if (z >= 0 && grid->bounds().contains(q) && c.unknown_box.contains(q) && !c.unknown_exempt.contains(q) &&
              grid->state(q) == map::CellState::Unknown)
            return false;
        }
    return true;
  };
  std::uniform_real_distribution<double> ux(-3.0, 3.0), uy(-2.5, 2.5), uz(0.1, 2.2);
  int unknown_blocked = 0;
  for (int i = 0; i < 4000; ++i) {
    const V3 p(ux(rng), uy(rng), uz(rng));
    const bool ref = reference(p);
    ASSERT_EQ(bc.free(p), ref) << "p = " << p.transpose();
    ASSERT_EQ(bc.free_uncached(p), ref) << "uncached, p = " << p.transpose();
    unknown_blocked += reference_free(*grid, c, p) && !ref;
  }
  EXPECT_GT(unknown_blocked, 50);
}

TEST(BodyClearance, ReachCoversTheGrownBodyAtEveryYaw) {
  const RobotBody body;
  const V3 r = detail::body_reach(body, 0.02);
  for (double yaw = 0.0; yaw < 3.2; yaw += 0.01) {
    const double c = std::abs(std::cos(yaw)), s = std::abs(std::sin(yaw));
    EXPECT_LE(c * 0.22 + s * 0.22, r.x() + 1e-12);
  }
  EXPECT_NEAR(r.x(), std::hypot(0.22, 0.22), 1e-12);
  EXPECT_NEAR(r.z(), 0.12, 1e-12);
}

// The default body grown by the front end's margin, with its extents for free_at_yaw.
detail::BodyClearanceConfig heading_config() {
  detail::BodyClearanceConfig c;
  c.reach = detail::body_reach(RobotBody{}, 0.02);
  c.ground_z = 0.1;
  c.yaw_half_extents = detail::body_half_extents(RobotBody{}, 0.02);
  return c;
}

// Two full-height walls 0.7 m apart leave the free cells |y| < 0.3: the body (0.44 x 0.44 m
// grown) fits lengthwise, not at any yaw (its 0.62 m diagonal box).
TEST(BodyClearance, TheBodyTurnedAlongANarrowGapFitsWhereTheAnyYawBoxDoesNot) {
  test::GridMap g(Aabb{V3(-2.0, -2.0, 0.0), V3(2.0, 2.0, 2.6)});
  g.fill_box(V3(-1.0, 0.35, 0.0), V3(1.0, 1.5, 2.6));
  g.fill_box(V3(-1.0, -1.5, 0.0), V3(1.0, -0.35, 2.6));
  g.finalize();
  detail::BodyClearanceConfig c = heading_config();
  detail::BodyClearance bc;
  bc.reset(g, c);
  constexpr double kPi = 3.14159265358979323846;
  for (const V3& p : {V3(0.0, 0.0, 0.1), V3(0.5, 0.04, 1.2)}) {
    EXPECT_FALSE(bc.free(p));
    EXPECT_TRUE(bc.free_at_yaw(p, 0.0));
    EXPECT_TRUE(bc.free_at_yaw(p, kPi + 0.1));
    EXPECT_TRUE(bc.free_at_yaw(p, 0.5 * kPi));  // a square body: turned a quarter it is aligned again
    EXPECT_FALSE(bc.free_at_yaw(p, 0.25 * kPi));
    EXPECT_FALSE(bc.free_at_yaw(p, std::numeric_limits<double>::quiet_NaN()));
  }
  EXPECT_FALSE(bc.free_at_yaw(V3(0.0, 0.0, 0.05), 0.0));  // below the ground height, whatever the yaw
  c.yaw_half_extents.setZero();  // no extents: the any-yaw answer
  bc.reset(g, c);
  EXPECT_FALSE(bc.free_at_yaw(V3(0.0, 0.0, 0.1), 0.0));
}

// free_at_yaw against the brute-force reference (any-yaw box, else the box at the yaw), and a
// body it admits does not overlap the inflated map at that yaw (Trajectory's body check).
TEST(BodyClearance, FreeAtYawMatchesBruteForceAndTheYawAwareBodyCheck) {
  const std::uint64_t seed = test::test_seed();
  SCOPED_TRACE("HENAV_TEST_SEED=" + std::to_string(seed));
  const sim::World w = sim::generate_world(sim::WorldKind::Corridor, seed);
  const Aabb region{V3(-6.0, -2.0, 0.0), V3(6.0, 2.0, 2.6)};
  const auto grid = test::grid_from_world(w, region);
  const RobotBody body;
  const detail::BodyClearanceConfig c = heading_config();
  detail::BodyClearance bc;
  bc.reset(*grid, c);
  std::mt19937 rng(static_cast<std::uint32_t>(seed));
  std::uniform_real_distribution<double> ux(-6.0, 6.0), uy(-1.6, 1.6), uz(0.1, 2.2), uyaw(-3.2, 3.2);
  int only_at_yaw = 0;
  for (int i = 0; i < 4000; ++i) {
    const V3 p(ux(rng), uy(rng), i % 2 == 0 ? 0.1 : uz(rng));
    const double yaw = uyaw(rng);
    // Every third query over a band of yaws, every third with the box grown.
    const double tol = i % 3 == 1 ? 0.25 : 0.0, grow = i % 3 == 2 ? 0.05 : 0.0;
    const Eigen::Vector2d h = c.yaw_half_extents + Eigen::Vector2d::Constant(grow);
    detail::BodyClearanceConfig at = c;
    at.reach.head<2>() = tol > 0.0 ? detail::reach_over_yaws(h, yaw, tol) : detail::reach_at_yaw(h, yaw);
    const bool any = reference_free(*grid, c, p);
    const bool ref = any || reference_free(*grid, at, p);
    ASSERT_EQ(bc.free_at_yaw(p, yaw, c.outside_is_blocked, tol, grow), ref) << "p = " << p.transpose() << ", yaw " << yaw;
    if (tol == 0.0 && grow == 0.0) {
      ASSERT_EQ(bc.free_at_yaw(p, yaw), ref);
    }
    if (ref) {
      EXPECT_FALSE(body_collides(*grid, body, p, yaw, 1)) << "p = " << p.transpose() << ", yaw " << yaw;
    }
    only_at_yaw += ref && !any;
  }
  EXPECT_GT(only_at_yaw, 50);
}

// reach_at_yaw / reach_over_yaws against the turned box's corners, sampled densely.
TEST(BodyClearance, ReachOverYawsIsTheLargestTurnedExtentInTheBand) {
  const auto sampled = [](const Eigen::Vector2d& h, double yaw, double tol) {
    Eigen::Vector2d r = Eigen::Vector2d::Zero();
    for (int k = 0; k <= 4000; ++k) {
      const double a = yaw - tol + 2.0 * tol * k / 4000.0;
      for (double sx : {-1.0, 1.0})
        for (double sy : {-1.0, 1.0}) {
          const Eigen::Vector2d c(sx * h.x(), sy * h.y());
          r = r.cwiseMax(Eigen::Vector2d(std::abs(std::cos(a) * c.x() - std::sin(a) * c.y()),
                                         std::abs(std::sin(a) * c.x() + std::cos(a) * c.y())));
        }
    }
    return r;
  };
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uyaw(-7.0, 7.0), utol(0.0, 0.8), uh(0.1, 0.5);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d h(uh(rng), uh(rng));
    const double yaw = uyaw(rng), tol = i % 5 == 0 ? 0.0 : utol(rng);
    const Eigen::Vector2d want = sampled(h, yaw, tol);
    const Eigen::Vector2d got = tol > 0.0 ? detail::reach_over_yaws(h, yaw, tol) : detail::reach_at_yaw(h, yaw);
    EXPECT_NEAR(got.x(), want.x(), 1e-6) << "h " << h.transpose() << " yaw " << yaw << " tol " << tol;
    EXPECT_NEAR(got.y(), want.y(), 1e-6) << "h " << h.transpose() << " yaw " << yaw << " tol " << tol;
  }
}

TEST(BodyClearance, SpaceMapAndResetFollowTheMap) {
  const sim::World w = test::box_world({{V3(2.0, -1.0, 0.0), V3(2.2, 1.0, 1.0)}}, Aabb{V3(-1, -3, 0), V3(6, 3, 2.6)});
  auto grid = test::grid_from_world(w, Aabb{V3(-1, -3, 0), V3(6, 3, 2.6)});
  detail::BodyClearanceConfig c;
  c.reach = detail::body_reach(RobotBody{}, 0.02);
  c.outside_is_blocked = false;
  detail::BodyClearance bc;
  bc.reset(*grid, c);
  const detail::BodySpaceMap space(&bc);
  // The centre 0.25 m from the wall face: free for a point, not for the body (reach 0.311).
  EXPECT_FALSE(grid->is_occupied_inflated(V3(1.75, 0.0, 0.5)));
  EXPECT_TRUE(space.is_occupied_inflated(V3(1.75, 0.0, 0.5)));
  EXPECT_FALSE(space.is_occupied_inflated(V3(1.65, 0.0, 0.5)));  // 0.35 m: fits
  EXPECT_FALSE(space.is_occupied_inflated(V3(1.0, 0.0, 0.5)));
  EXPECT_FALSE(space.is_occupied_inflated(V3(2.1, 0.0, 1.6)));  // above the wall
  EXPECT_TRUE(space.is_occupied_inflated(V3(2.1, 0.0, 0.05)));  // below the ground height
  EXPECT_FALSE(space.is_occupied_inflated(V3(20.0, 0.0, 0.5)));  // outside the window: as the map
  EXPECT_TRUE(space.ray_blocked(V3(0.0, 0.0, 0.5), V3(4.0, 0.0, 0.5), true));
  EXPECT_FALSE(space.ray_blocked(V3(0.0, 0.0, 1.8), V3(4.0, 0.0, 1.8), true));
  // A new generation sees an edited map.
  grid->fill_box(V3(0.9, -0.1, 0.0), V3(1.1, 0.1, 2.0));
  grid->finalize();
  bc.reset(*grid, c);
  EXPECT_TRUE(space.is_occupied_inflated(V3(1.0, 0.0, 0.5)));
}

TEST(PathSegment, PositionMatchesEvaluate) {
  std::mt19937 rng(static_cast<std::uint32_t>(test::test_seed()));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    PathSegment s;
    s.kind = i % 2 == 0 ? SegmentKind::Unicycle : SegmentKind::Polynomial;
    s.duration = 0.6 + 0.5 * u(rng);
    s.p0 = V3(u(rng), u(rng), 0.1 + std::abs(u(rng)));
    s.v0 = V3(u(rng), u(rng), u(rng));
    s.c2 = V3(u(rng), u(rng), u(rng));
    s.c3 = V3(u(rng), u(rng), u(rng));
    s.speed0 = 1.0 + u(rng);
    s.accel_lon = 3.0 * u(rng);
    s.yaw0 = 3.0 * u(rng);
    s.yaw_rate = i % 10 == 0 ? 1e-9 : 1.5 * u(rng);
    for (double t = -0.1; t <= s.duration + 0.1; t += 0.05)
      ASSERT_LE((s.position(t) - s.evaluate(t).p).norm(), 1e-9) << "i = " << i << " t = " << t;
  }
}

// Lazy checking keeps exactly the nodes an eager check keeps: same status, same path cost,
// fewer primitive checks.
TEST(HybridAStar, LazyCollisionCheckFindsTheEagerPath) {
  const std::uint64_t seed = test::test_seed();
  SCOPED_TRACE("HENAV_TEST_SEED=" + std::to_string(seed));
  int compared = 0;
  for (std::uint64_t s = 0; s < 4; ++s) {
    const auto kind = s % 2 == 0 ? sim::WorldKind::Room : sim::WorldKind::Corridor;
    const test::AgScene sc = test::make_ag_scene(kind, seed + s);
    const sim::World& w = sc.world;
    PlanningProblem pb;
    pb.start.p = sc.start;
    pb.start.yaw = 0.0;
    pb.goal.p = sc.goal;
    pb.map = sc.grid.get();
    HybridAStarParams eager_p;
    eager_p.lazy_collision_check = false;
    HybridAStar lazy, eager(eager_p);
    // No deadline: a wall-clock limit makes the comparison depend on the machine (the eager
    // search ran past 5 s under ASan on a loaded machine); the node pool still bounds it.
    const Termination limit = Termination::never();
    const SearchResult a = lazy.search(pb, limit), b = eager.search(pb, limit);
    ASSERT_EQ(a.status, b.status) << a.message << " / " << b.message;
    if (!has_path(a.status)) continue;
    ++compared;
    EXPECT_NEAR(a.stats.best_cost, b.stats.best_cost, 1e-9 * std::max(1.0, b.stats.best_cost));
    EXPECT_EQ(a.segments.size(), b.segments.size());
    const test::PathReport rep = test::check_path(a, w, pb.body, lazy.params(), 0.01);
    EXPECT_TRUE(rep.collision_free) << "t = " << rep.first_collision_t;
  }
  EXPECT_GT(compared, 0);
}

}  // namespace
}  // namespace henav::plan
