// AgPlanner: front end + rebound optimiser on seeded rooms and box worlds, checked against the
// true world (robot body, dense), limits, ground confinement, modes, energy; statuses.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "agp_test_util.hpp"
#include "henav/plan/detail/body_clearance.hpp"
#include "plan_scene.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/ag_planner.hpp"

namespace henav::plan {
namespace {

using V3 = Eigen::Vector3d;

PlanningProblem problem_for(const map::OccupancyQuery& m, const V3& start, const V3& goal) {
  PlanningProblem p;
  p.start.p = start;
  p.start.yaw = 0.0;
  p.goal.p = goal;
  p.map = &m;
  return p;
}

void expect_valid(const PlanResult& r, const sim::World& world, const PlanningProblem& p, test::TrajReport* out = nullptr) {
  ASSERT_TRUE(has_path(r.status)) << to_string(r.status) << ": " << r.message;
  ASSERT_FALSE(r.trajectory.empty());
  const test::TrajReport rep = test::check_trajectory(r.trajectory, world, p.body);
  EXPECT_TRUE(rep.collision_free) << "collision at t = " << rep.first_collision_t << " (" << r.message << ")";
  const double tol = 1.0 + AgPlannerParams{}.optimizer.feasibility_tolerance;
  EXPECT_LE(rep.max_vel_axis, p.limits.max_vel * tol + 1e-3);
  EXPECT_LE(rep.max_acc_axis, p.limits.max_acc * tol + 1e-3);
  EXPECT_LE(rep.max_ground_dz, 1e-9);
  EXPECT_LE((r.trajectory.sample(r.trajectory.start_time()).p - p.start.p).norm(), 0.02);
  if (r.status == PlanStatus::Success) {
    V3 g = p.goal.p;
    g.z() = 0.1;
    EXPECT_LE((r.trajectory.sample(r.trajectory.end_time()).p - g).norm(), p.goal.tolerance + 0.02);
  }
  if (out) *out = rep;
}

TEST(AgPlanner, ParamsValidate) {
  AgPlannerParams p;
  EXPECT_TRUE(p.validate().is_ok());
  p.min_samples = 1;
  EXPECT_NE(p.validate().message().find("min_samples"), std::string::npos);
  EXPECT_THROW(AgPlanner{p}, Error);
  p = {};
  p.front_end.max_tau = -1.0;
  EXPECT_NE(p.validate().message().find("front_end"), std::string::npos);
  p = {};
  p.ground_judge.hysteresis = 0.5;
  EXPECT_FALSE(p.validate().is_ok());
  EXPECT_EQ(AgPlannerParams{}.optimizer.max_guide_expansions, kAgGuideExpansions);
}

TEST(AgPlanner, BadInputsGiveStatuses) {
  const sim::World world = test::box_world({{V3(2.0, -1.0, 0.0), V3(2.5, 1.0, 1.0)}}, Aabb{V3(-1, -3, 0), V3(8, 3, 2.6)});
  const auto grid = test::grid_from_world(world, Aabb{V3(-1, -3, 0), V3(8, 3, 2.6)});
  AgPlanner planner;
  PlanningProblem p = problem_for(*grid, V3(0, 0, 0.1), V3(5, 0, 0.1));
  p.map = nullptr;
  EXPECT_EQ(planner.plan(p).status, PlanStatus::InvalidInput);
  p = problem_for(*grid, V3(0, std::numeric_limits<double>::quiet_NaN(), 0.1), V3(5, 0, 0.1));
  const PlanResult nan = planner.plan(p);
  EXPECT_EQ(nan.status, PlanStatus::InvalidInput);
  EXPECT_FALSE(nan.message.empty());
  p = problem_for(*grid, V3(2.25, 0, 0.1), V3(5, 0, 0.1));
  EXPECT_EQ(planner.plan(p).status, PlanStatus::StartInCollision);
  p = problem_for(*grid, V3(0, 0, 0.1), V3(2.25, 0, 0.1));
  EXPECT_EQ(planner.plan(p).status, PlanStatus::GoalInCollision);
  p = problem_for(*grid, V3(0, 0, 0.1), V3(5, 0, 0.1));
  EXPECT_EQ(planner.plan(p, Termination::after(0.0)).status, PlanStatus::Timeout);
  std::atomic<bool> cancel{true};
  EXPECT_EQ(planner.plan(p, Termination::never(&cancel)).status, PlanStatus::Cancelled);
  EXPECT_EQ(planner.plan(p, Termination::never(), std::nan("")).status, PlanStatus::InvalidInput);
}

TEST(AgPlanner, FliesOverTheRoomBarrierAndLandsAfterIt) {
  for (std::uint64_t seed : {1u, 2u}) {
    SCOPED_TRACE(seed);
    const test::AgScene s = test::make_ag_scene(sim::WorldKind::Room, seed);
    AgPlanner planner;
    const PlanningProblem p = problem_for(*s.grid, s.start, s.goal);
    const PlanResult r = planner.plan(p, Termination::never(), 10.0);
    test::TrajReport rep;
    expect_valid(r, s.world, p, &rep);
    EXPECT_EQ(r.status, PlanStatus::Success) << r.message;
    EXPECT_DOUBLE_EQ(r.trajectory.start_time(), 10.0);
    EXPECT_GT(rep.max_z, 1.5 + 0.1);  // over the 1.5 m barrier
    EXPECT_GE(r.trajectory.mode_switches(), 2);
    EXPECT_EQ(r.trajectory.sample(r.trajectory.start_time()).mode, Mode::Ground);
    EXPECT_EQ(r.trajectory.sample(r.trajectory.end_time()).mode, Mode::Ground);  // landed
    // Aerial when crossing the barrier (x = 0).
    for (double t = r.trajectory.start_time(); t < r.trajectory.end_time(); t += 0.01) {
      const Setpoint sp = r.trajectory.sample(t);
      if (std::abs(sp.p.x()) < 0.2) {
        EXPECT_EQ(sp.mode, Mode::Aerial);
      }
    }
    EXPECT_GT(r.timings.total_ms, 0.0);
    EXPECT_GE(r.timings.total_ms, r.timings.front_end_ms);
    EXPECT_GT(r.search.expansions, 0u);
    EXPECT_GT(r.trajectory.energy(EnergyModel{}), 0.0);
  }
}

// NLopt's L-BFGS reports a stalled line search as a generic failure (NLOPT_FAILURE, thrown as
// std::runtime_error); with a finite best point that is the solver's answer, to be judged by the
// collision and feasibility checks, not a numerical failure.
TEST(AgPlanner, StalledLineSearchIsNotANumericalFailure) {
  int optimised = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE(seed);
    const test::AgScene s = test::make_ag_scene(sim::WorldKind::Room, seed);
    AgPlanner planner;
    const PlanResult r = planner.plan(problem_for(*s.grid, s.start, s.goal), Termination::never(), 0.0);
    if (r.optimize.status == OptimizeStatus::InvalidInput) continue;  // the optimiser did not run
    ++optimised;
    EXPECT_NE(r.optimize.status, OptimizeStatus::NumericalFailure) << r.optimize.message;
  }
  EXPECT_GE(optimised, 3);
}

const Aabb kRegion{V3(-1.0, -3.0, 0.0), V3(8.0, 3.0, 2.6)};

TEST(AgPlanner, DrivesAroundAShortWallAndFliesOverAFullWidthOne) {
  // Short wall: 1.2 m wide, a free lane either side. Full wall: the whole region's width.
  const sim::World short_world = test::box_world({{V3(3.0, -0.6, 0.0), V3(3.3, 0.6, 1.0)}}, kRegion);
  const sim::World full_world = test::box_world({{V3(3.0, -3.5, 0.0), V3(3.3, 3.5, 1.0)}}, kRegion);
  const auto short_grid = test::grid_from_world(short_world, kRegion);
  const auto full_grid = test::grid_from_world(full_world, kRegion);
  AgPlanner planner;
  const PlanningProblem ps = problem_for(*short_grid, V3(0, 0, 0.1), V3(6, 0, 0.1));
  const PlanningProblem pf = problem_for(*full_grid, V3(0, 0, 0.1), V3(6, 0, 0.1));
  const PlanResult rs = planner.plan(ps);
  const PlanResult rf = planner.plan(pf);
  test::TrajReport a, b;
  expect_valid(rs, short_world, ps, &a);
  expect_valid(rf, full_world, pf, &b);
  EXPECT_EQ(rs.trajectory.mode_switches(), 0);
  EXPECT_LE(a.max_z, 0.1 + 1e-9);
  EXPECT_GE(rf.trajectory.mode_switches(), 2);
  EXPECT_GT(b.max_z, 1.0);
  const EnergyModel e;
  EXPECT_LT(rs.trajectory.energy(e), rf.trajectory.energy(e));
  EXPECT_EQ(rs.trajectory.energy_breakdown(e).takeoffs, 0);
  EXPECT_EQ(rf.trajectory.energy_breakdown(e).takeoffs, 1);
}

// Walls up to the ceiling leave a 0.7 m gap (free cells |y| < 0.3): the trajectory drives through
// it lengthwise and clears the walls at its own yaw along its whole length; checked at any yaw
// the gap is closed and no trajectory is returned.
TEST(AgPlanner, DrivesLengthwiseThroughAGapTheAnyYawBoxDoesNotFit) {
  const sim::World world =
      test::box_world({{V3(2.9, -3.5, 0.0), V3(3.4, -0.35, 2.6)}, {V3(2.9, 0.35, 0.0), V3(3.4, 3.5, 2.6)}}, kRegion);
  const auto grid = test::grid_from_world(world, kRegion);
  const PlanningProblem p = problem_for(*grid, V3(0, 0, 0.1), V3(6, 0, 0.1));
  AgPlanner planner;
  const PlanResult r = planner.plan(p);
  test::TrajReport rep;
  expect_valid(r, world, p, &rep);
  EXPECT_EQ(r.status, PlanStatus::Success) << r.message;
  EXPECT_EQ(r.trajectory.mode_switches(), 0);
  const Trajectory& tr = r.trajectory;
  for (double t = tr.start_time(); t <= tr.end_time(); t += 0.01) {
    const Setpoint s = tr.sample(t);
    ASSERT_FALSE(body_collides(*grid, p.body, s.p, s.yaw, 1)) << "t = " << t << ", p = " << s.p.transpose();
  }

  AgPlannerParams any_yaw;
  any_yaw.front_end.heading_aware_body = false;
  any_yaw.front_end.allow_flight = false;  // (the walls reach the ceiling; exhausting the air takes seconds)
  AgPlanner blind(any_yaw);
  EXPECT_FALSE(has_path(blind.plan(p).status));
}

// Corridor pairs as BM_AgPlanNew7m builds them (start at the world's start, goal 7 m along the
// corridor where the body fits, LocalMap from the true world): some heading-admitted flights fail
// the final check at the trajectory's lagging yaw, and the any-yaw retry plans them.
TEST(AgPlanner, RetriesAtAnyYawWhenTheHeadingsPathFailsTheFinalCheck) {
  AgPlanner planner;
  int retried = 0, planned = 0;
  for (std::uint64_t seed = 1; seed <= 16; ++seed) {
    const sim::World w = sim::generate_world(sim::WorldKind::Corridor, seed);
    const V3 a(w.start().x(), w.start().y(), 0.1);
    const auto m = test::local_map_from_world(w, a + V3(3.5, 0.0, 0.0));
    RobotBody big;  // the front end's goal test, any yaw
    const double r = detail::body_reach(big, HybridAStarParams{}.body_margin).x();
    big.box_size = V3(2.0 * r + 2e-3, 2.0 * r + 2e-3, 2.0 * (big.half_height() + 0.02) + 2e-3);
    if (body_collides(*m, big, a, 0.0)) continue;
    V3 b = a + V3(7.0, 0.0, 0.0);
    for (int k = 1; k <= 20 && body_collides(*m, big, b, 0.0); ++k) b = a + V3(7.0 + 0.1 * ((k + 1) / 2) * (k % 2 == 1 ? -1.0 : 1.0), 0.0, 0.0);
    if (body_collides(*m, big, b, 0.0)) continue;
    const PlanResult res = planner.plan(problem_for(*m, a, b));
    ++planned;
    EXPECT_TRUE(has_path(res.status)) << "seed " << seed << ": " << res.message;
    if (res.message.find("front end at any yaw") != std::string::npos) ++retried;
  }
  EXPECT_GE(planned, 6);
  EXPECT_GE(retried, 1);
}

TEST(AgPlanner, DrivesAroundAWideWallWhenTheDetourCostsLessThanAnyFlight) {
  // A 6 m wide, 1 m high wall across the straight line, a free lane either side: driving round it
  // (about 9 m) costs far less energy than the cheapest conceivable flight over it. FP's
  // heuristic weight (lambda_heu 5) flew here (5.7 kJ); the default must drive.
  const Aabb region{V3(-1.0, -6.0, 0.0), V3(7.0, 6.0, 2.6)};
  const sim::World world = test::box_world({{V3(3.0, -3.0, 0.0), V3(3.3, 3.0, 1.0)}}, region);
  const auto grid = test::grid_from_world(world, region);
  AgPlanner planner;
  const PlanningProblem p = problem_for(*grid, V3(0, 0, 0.1), V3(6, 0, 0.1));
  const PlanResult r = planner.plan(p);
  test::TrajReport rep;
  expect_valid(r, world, p, &rep);
  EXPECT_EQ(r.trajectory.mode_switches(), 0);
  EXPECT_LE(rep.max_z, 0.1 + 1e-9);
  // Cheapest flight over: take off, 6 m straight at max_vel, land.
  const EnergyModel e;
  const double flight_lower_bound = e.takeoff_energy_j + e.landing_energy_j + e.fly_power_w * 6.0 / p.limits.max_vel;
  EXPECT_LT(r.trajectory.energy(e), flight_lower_bound);
}

TEST(AgPlanner, FrontEndOnlyReturnsTheFittedPath) {
  const sim::World world = test::box_world({{V3(3.0, -0.6, 0.0), V3(3.3, 0.6, 1.0)}}, kRegion);
  const auto grid = test::grid_from_world(world, kRegion);
  AgPlannerParams params;
  params.optimize = false;
  AgPlanner planner(params);
  const PlanningProblem p = problem_for(*grid, V3(0, 0, 0.1), V3(6, 0, 0.1));
  const PlanResult r = planner.plan(p);
  expect_valid(r, world, p);
  EXPECT_FALSE(r.used_fallback);
  EXPECT_EQ(r.optimize.status, OptimizeStatus::InvalidInput);  // did not run
  EXPECT_NE(r.message.find("front-end path"), std::string::npos);
}

TEST(AgPlanner, StartAtTheGoalHoldsTheStart) {
  const auto grid = test::grid_from_world(test::box_world({}, kRegion), kRegion);
  AgPlanner planner;
  const PlanResult r = planner.plan(problem_for(*grid, V3(1, 0, 0.1), V3(1.05, 0, 0.1)));
  ASSERT_TRUE(has_path(r.status)) << r.message;
  EXPECT_LE((r.trajectory.sample(0.5).p - V3(1, 0, 0.1)).norm(), 0.1);
}

}  // namespace
}  // namespace henav::plan
