// The baselines (ego, esdf, astar) in the checks AG-Planner passes: robot body along the whole
// trajectory against the TRUE world on seeded rooms and corridors, limits, statuses for bad
// input; and what sets each apart (ego flies everywhere, astar has no optimisation stage, esdf
// rebuilds its ESDF only after a map update and reports that time).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <utility>
#include <vector>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <string>

#include "agp_test_util.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/plan/baselines.hpp"
#include "henav/plan/replanner.hpp"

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

std::unique_ptr<LocalPlanner> make(const std::string& name) {
  if (name == "ego") return make_ego_planner();
  if (name == "esdf") return make_esdf_planner();
  return make_astar_planner();
}

void expect_valid(const PlanResult& r, const sim::World& world, const PlanningProblem& p, test::TrajReport* out = nullptr) {
  ASSERT_TRUE(has_path(r.status)) << to_string(r.status) << ": " << r.message;
  ASSERT_FALSE(r.trajectory.empty());
  const test::TrajReport rep = test::check_trajectory(r.trajectory, world, p.body);
  EXPECT_TRUE(rep.collision_free) << "collision at t = " << rep.first_collision_t << " (" << r.message << ")";
  EXPECT_LE(rep.max_vel_axis, p.limits.max_vel * 1.05 + 1e-3);
  EXPECT_LE(rep.max_acc_axis, p.limits.max_acc * 1.05 + 1e-3);
  EXPECT_LE((r.trajectory.sample(r.trajectory.start_time()).p - p.start.p).norm(), 0.02);
  EXPECT_GE(r.timings.total_ms, r.timings.front_end_ms);
  EXPECT_GE(r.timings.total_ms, r.timings.map_prep_ms);
  if (out) *out = rep;
}

const Aabb kRegion{V3(-1.0, -3.0, 0.0), V3(8.0, 3.0, 2.6)};

class Baseline : public ::testing::TestWithParam<std::string> {};

TEST_P(Baseline, NameFactoryAndParams) {
  auto p = make(GetParam());
  EXPECT_EQ(p->name(), GetParam());
  EgoPlannerParams e;
  EXPECT_TRUE(e.validate().is_ok());
  EXPECT_DOUBLE_EQ(e.optimizer.astar.aerial_penalty, 0.0);
  e.flight_height = -1.0;
  EXPECT_NE(e.validate().message().find("flight_height"), std::string::npos);
  EXPECT_THROW(make_ego_planner(e), Error);
  EsdfPlannerParams s;
  EXPECT_TRUE(s.validate().is_ok());
  EXPECT_TRUE(s.front_end.tabv_compat);
  s.dist0 = 0.0;
  EXPECT_NE(s.validate().message().find("dist0"), std::string::npos);
  EXPECT_THROW(make_esdf_planner(s), Error);
  AstarPlannerParams a;
  EXPECT_TRUE(a.validate().is_ok());
  a.step = std::nan("");
  EXPECT_NE(a.validate().message().find("step"), std::string::npos);
  EXPECT_THROW(make_astar_planner(a), Error);
}

TEST_P(Baseline, BadInputsGiveStatuses) {
  const sim::World world = test::box_world({{V3(2.0, -1.0, 0.0), V3(2.5, 1.0, 1.0)}}, kRegion);
  const auto grid = test::grid_from_world(world, kRegion);
  auto planner = make(GetParam());
  PlanningProblem p = problem_for(*grid, V3(0, 0, 0.1), V3(5, 0, 0.1));
  p.map = nullptr;
  EXPECT_EQ(planner->plan(p).status, PlanStatus::InvalidInput);
  p = problem_for(*grid, V3(0, std::numeric_limits<double>::quiet_NaN(), 0.1), V3(5, 0, 0.1));
  const PlanResult nan = planner->plan(p);
  EXPECT_EQ(nan.status, PlanStatus::InvalidInput);
  EXPECT_FALSE(nan.message.empty());
  p = problem_for(*grid, V3(0, 0, 0.1), V3(5, std::numeric_limits<double>::infinity(), 0.1));
  EXPECT_EQ(planner->plan(p).status, PlanStatus::InvalidInput);
  p = problem_for(*grid, V3(2.25, 0, 0.1), V3(5, 0, 0.1));
  EXPECT_EQ(planner->plan(p).status, PlanStatus::StartInCollision);
  p = problem_for(*grid, V3(0, 0, 0.1), V3(2.25, 0, 0.1));
  EXPECT_EQ(planner->plan(p).status, PlanStatus::GoalInCollision);
  p = problem_for(*grid, V3(0, 0, 0.1), V3(5, 0, 0.1));
  EXPECT_EQ(planner->plan(p, Termination::after(0.0)).status, PlanStatus::Timeout);
  std::atomic<bool> cancel{true};
  EXPECT_EQ(planner->plan(p, Termination::never(&cancel)).status, PlanStatus::Cancelled);
  EXPECT_EQ(planner->plan(p, Termination::never(), std::nan("")).status, PlanStatus::InvalidInput);
}

TEST_P(Baseline, CollisionFreeOnSeededRoomsAndCorridors) {
  struct Case {
    sim::WorldKind kind;
    std::uint64_t seed;
  };
  int planned = 0;
  for (const Case c : {Case{sim::WorldKind::Room, 1}, Case{sim::WorldKind::Room, 2}, Case{sim::WorldKind::Corridor, 2},
                       Case{sim::WorldKind::Corridor, 4}}) {
    SCOPED_TRACE(std::string(sim::to_string(c.kind)) + " seed " + std::to_string(c.seed));
    const test::AgScene s = test::make_ag_scene(c.kind, c.seed);
    auto planner = make(GetParam());
    const PlanningProblem p = problem_for(*s.grid, s.start, s.goal);
    const PlanResult r = planner->plan(p, Termination::never(), 5.0);
    expect_valid(r, s.world, p);
    if (!has_path(r.status)) continue;
    ++planned;
    EXPECT_DOUBLE_EQ(r.trajectory.start_time(), 5.0);
    if (r.status == PlanStatus::Success) {
      V3 g = p.goal.p;
      g.z() = 0.1;
      EXPECT_LE((r.trajectory.sample(r.trajectory.end_time()).p - g).norm(), p.goal.tolerance + 0.02);
    }
    if (c.kind == sim::WorldKind::Room) {
      // Over the 1.5 m barrier at x = 0.
      double max_z = 0.0;
      for (double t = r.trajectory.start_time(); t <= r.trajectory.end_time(); t += 0.02)
        max_z = std::max(max_z, r.trajectory.sample(t).p.z());
      EXPECT_GT(max_z, 1.5 + 0.1);
    }
  }
  EXPECT_EQ(planned, 4);
}

INSTANTIATE_TEST_SUITE_P(All, Baseline, ::testing::Values("ego", "esdf", "astar"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

// Where AG-Planner drives around a short wall, ego flies: every control point aerial, off the
// floor at flight height, aerial all the way.
TEST(EgoBaseline, FliesWhereAgPlannerDrives) {
  const sim::World world = test::box_world({{V3(3.0, -0.6, 0.0), V3(3.3, 0.6, 1.0)}}, kRegion);
  const auto grid = test::grid_from_world(world, kRegion);
  const PlanningProblem p = problem_for(*grid, V3(0, 0, 0.1), V3(6, 0, 0.1));
  AgPlanner ag;
  const PlanResult ra = ag.plan(p);
  test::TrajReport a, e;
  expect_valid(ra, world, p, &a);
  EXPECT_EQ(ra.trajectory.mode_switches(), 0);
  EXPECT_LE(a.max_z, 0.1 + 1e-9);
  auto ego = make_ego_planner();
  const PlanResult re = ego->plan(p);
  expect_valid(re, world, p, &e);
  for (Mode m : re.trajectory.modes()) EXPECT_EQ(m, Mode::Aerial);
  EXPECT_GT(e.max_z, EgoPlannerParams{}.flight_height - 0.05);
  const EnergyModel model;
  const EnergyBreakdown eb = re.trajectory.energy_breakdown(model);
  EXPECT_GT(eb.total_j(), ra.trajectory.energy(model));
  EXPECT_GT(re.optimize.iterations, 0);  // the rebound optimiser ran
}

// EGO's check of only the nearer 2/3 (available as an option): a full-width wall 75 % of the
// way along lets the option return a trajectory that hits it in its last third, while the
// default (whole trajectory) never returns a colliding one.
TEST(EgoBaseline, TwoThirdsCheckLetsTheLastThirdThrough) {
  const sim::World world = test::box_world({{V3(5.3, -3.5, 0.0), V3(5.45, 3.5, 1.2)}}, kRegion);
  const auto grid = test::grid_from_world(world, kRegion);
  const PlanningProblem p = problem_for(*grid, V3(0, 0, 0.1), V3(6.3, 0, 0.1));
  EgoPlannerParams e;
  e.check_first_two_thirds = true;
  e.astar_initial_path_fallback = false;
  const PlanResult r = make_ego_planner(e)->plan(p);
  ASSERT_TRUE(has_path(r.status)) << r.message;
  const test::TrajReport rep = test::check_trajectory(r.trajectory, world, p.body);
  EXPECT_FALSE(rep.collision_free);
  EXPECT_GT(rep.first_collision_t, r.trajectory.duration() * 2.0 / 3.0 - 1e-9);
  const PlanResult whole = make_ego_planner()->plan(p);
  if (has_path(whole.status)) expect_valid(whole, world, p);
}

// astar: no optimisation stage; it prefers the ground (drives around the short wall) and flies
// over a full-width one.
TEST(AstarBaseline, NoOptimisationStageAndAGroundPreference) {
  const sim::World short_world = test::box_world({{V3(3.0, -0.6, 0.0), V3(3.3, 0.6, 1.0)}}, kRegion);
  const sim::World full_world = test::box_world({{V3(3.0, -3.5, 0.0), V3(3.3, 3.5, 1.0)}}, kRegion);
  const auto sg = test::grid_from_world(short_world, kRegion);
  const auto fg = test::grid_from_world(full_world, kRegion);
  auto planner = make_astar_planner();
  const PlanningProblem ps = problem_for(*sg, V3(0, 0, 0.1), V3(6, 0, 0.1));
  const PlanningProblem pf = problem_for(*fg, V3(0, 0, 0.1), V3(6, 0, 0.1));
  const PlanResult rs = planner->plan(ps), rf = planner->plan(pf);
  test::TrajReport a, b;
  expect_valid(rs, short_world, ps, &a);
  expect_valid(rf, full_world, pf, &b);
  for (const PlanResult* r : {&rs, &rf}) {
    EXPECT_EQ(r->optimize.status, OptimizeStatus::InvalidInput);  // did not run
    EXPECT_EQ(r->optimize.iterations, 0);
    EXPECT_DOUBLE_EQ(r->timings.optimize_ms, 0.0);
    EXPECT_GT(r->search.expansions, 0u);
  }
  EXPECT_EQ(rs.trajectory.mode_switches(), 0);
  EXPECT_LE(a.max_z, 0.1 + 1e-9);
  EXPECT_GE(rf.trajectory.mode_switches(), 2);
  EXPECT_GT(b.max_z, 1.0);
}

// esdf: the ESDF is rebuilt on the first call and after notify_map_updated(), not otherwise;
// its time is in map_prep_ms and inside total_ms.
TEST(EsdfBaseline, RebuildsTheEsdfOnlyAfterAMapUpdate) {
  const sim::World world = test::box_world({{V3(3.0, -3.5, 0.0), V3(3.3, 3.5, 1.0)}}, kRegion);
  const auto grid = test::grid_from_world(world, kRegion);
  auto planner = make_esdf_planner();
  const PlanningProblem p = problem_for(*grid, V3(0, 0, 0.1), V3(6, 0, 0.1));
  const PlanResult r1 = planner->plan(p);
  test::TrajReport rep;
  expect_valid(r1, world, p, &rep);
  EXPECT_GT(r1.timings.map_prep_ms, 0.0);
  EXPECT_GE(r1.trajectory.mode_switches(), 1);  // takes off over the full-width wall (horizon 5 m: may end aerial)
  EXPECT_GT(rep.max_z, 1.0);
  EXPECT_GT(r1.optimize.iterations, 0);
  EXPECT_EQ(r1.optimize.term_costs.count("esdf_distance"), 1u);
  const PlanResult r2 = planner->plan(p);
  ASSERT_TRUE(has_path(r2.status)) << r2.message;
  EXPECT_DOUBLE_EQ(r2.timings.map_prep_ms, 0.0);
  planner->notify_map_updated();
  const PlanResult r3 = planner->plan(p);
  ASSERT_TRUE(has_path(r3.status)) << r3.message;
  EXPECT_GT(r3.timings.map_prep_ms, 0.0);
  EXPECT_GE(r3.timings.total_ms, r3.timings.map_prep_ms + r3.timings.front_end_ms);
}

// Every baseline runs in the Replanner (perfect tracking) to the goal on a box world.
TEST(Baselines, RunInTheReplannerToTheGoal) {
  const sim::World world = test::box_world({{V3(3.0, -0.6, 0.0), V3(3.3, 0.6, 1.0)}}, kRegion);
  const auto grid = test::grid_from_world(world, kRegion);
  for (const char* name : {"ego", "esdf", "astar"}) {
    SCOPED_TRACE(name);
    Replanner rp(ReplannerParams{}, make(name));
    EXPECT_EQ(rp.planner().name(), name);
    Goal g;
    g.p = V3(6.5, 0.0, 0.1);
    ASSERT_TRUE(rp.set_goal(g).is_ok());
    State odom;
    odom.p = V3(0, 0, 0.1);
    odom.yaw = 0.0;
    bool collided = false;
    double t = 0.0;
    for (; t < 30.0 && !rp.goal_reached(); t += 0.01) {
      rp.update(t, odom, *grid);
      const Setpoint sp = rp.setpoint(t);
      odom = to_state(sp);
      collided |= world.collides(RobotBody{}, Pose::from_xyz_yaw(sp.p, sp.yaw));
    }
    EXPECT_TRUE(rp.goal_reached()) << "after " << t << " s, state " << to_string(rp.state());
    EXPECT_FALSE(collided);
  }
}


// Not a test: prints plan() timings of every method on seeded scenes (one planner per method,
// reused; median of `reps` calls per scene; the ESDF is rebuilt on every call via
// notify_map_updated(), as after each map update in the Pipeline). Run with
//   henav_plan_tests --gtest_also_run_disabled_tests --gtest_filter='*ReportPlanTimes*'
TEST(Baselines, DISABLED_ReportPlanTimes) {
  const int reps = 3;
  std::vector<std::pair<std::string, std::unique_ptr<LocalPlanner>>> methods;
  methods.emplace_back("ag", std::make_unique<AgPlanner>());
  for (const char* n : {"ego", "esdf", "astar"}) methods.emplace_back(n, make(n));
  std::printf("%-9s %-4s %-6s %-18s %9s %9s %9s %9s %9s\n", "world", "seed", "method", "status", "total_ms", "front_ms",
              "opt_ms", "refine_ms", "map_ms");
  for (sim::WorldKind kind : {sim::WorldKind::Room, sim::WorldKind::Corridor})
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      const test::AgScene s = test::make_ag_scene(kind, seed);
      const PlanningProblem p = problem_for(*s.grid, s.start, s.goal);
      {
        map::Esdf esdf;
        map::EsdfBuildStats st;
        Aabb box = s.grid->bounds();
        box.max.z() = std::min(box.max.z(), 2.5);
        if (esdf.build(*s.grid, box, &st).is_ok())
          std::printf("# ESDF %zu cells (%zu obstacle): occupancy %.2f ms, transform %.2f ms\n", st.cells,
                      st.obstacle_cells, st.occupancy_ms, st.transform_ms);
      }
      for (auto& [name, planner] : methods) {
        std::vector<PlanResult> rs;
        for (int k = 0; k < reps; ++k) {
          planner->notify_map_updated();
          rs.push_back(planner->plan(p));
        }
        auto med = [&](auto f) {
          std::vector<double> v;
          for (const PlanResult& r : rs) v.push_back(f(r));
          std::sort(v.begin(), v.end());
          return v[v.size() / 2];
        };
        const PlanResult& r = rs.back();
        bool free = false;
        if (has_path(r.status)) free = test::check_trajectory(r.trajectory, s.world, p.body).collision_free;
        std::printf("%-9s %-4d %-6s %-18s %9.2f %9.2f %9.2f %9.2f %9.2f %s%s\n", std::string(sim::to_string(kind)).c_str(),
                    static_cast<int>(seed), name.c_str(), std::string(to_string(r.status)).c_str(),
                    med([](const PlanResult& x) { return x.timings.total_ms; }),
                    med([](const PlanResult& x) { return x.timings.front_end_ms; }),
                    med([](const PlanResult& x) { return x.timings.optimize_ms; }),
                    med([](const PlanResult& x) { return x.timings.refine_ms; }),
                    med([](const PlanResult& x) { return x.timings.map_prep_ms; }),
                    has_path(r.status) ? (free ? "truth-free" : "TRUTH-COLLISION") : "", r.used_fallback ? " fallback" : "");
        if (r.used_fallback || !has_path(r.status)) std::printf("#   %s\n", r.message.c_str());
      }
    }
}

}  // namespace
}  // namespace henav::plan
