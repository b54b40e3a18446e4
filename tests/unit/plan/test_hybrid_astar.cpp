#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "henav/core/error.hpp"
#include "henav/plan/detail/hybrid_astar_math.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/sim/world_gen.hpp"
#include "plan_test_util.hpp"

namespace henav::plan {
namespace {

using test::BoxSpec;
using V3 = Eigen::Vector3d;

constexpr double kGround = 0.1;  // body centre on the floor for the default body

// A scene: a true world and its ground-truth grid over the region.
struct Scene {
  sim::World world;
  std::unique_ptr<test::GridMap> grid;
};

Scene make_scene(const std::vector<BoxSpec>& boxes, const Aabb& region) {
  Scene s;
  s.world = test::box_world(boxes, region);
  s.grid = test::grid_from_world(s.world, region);
  return s;
}

const Aabb kRegion{V3(-1.0, -3.0, 0.0), V3(8.0, 3.0, 2.6)};

PlanningProblem ground_problem(const map::OccupancyQuery& m, const V3& start, const V3& goal) {
  PlanningProblem p;
  p.start.p = start;
  p.start.yaw = 0.0;
  p.goal.p = goal;
  p.goal.tolerance = 0.3;
  p.map = &m;
  return p;
}

// Every sample collision-free against the true world, within limits, ground samples on the floor,
// no sideways motion on the ground.
void expect_valid_path(const SearchResult& r, const sim::World& world, const PlanningProblem& p,
                       const HybridAStarParams& params, test::PathReport* out = nullptr) {
  ASSERT_TRUE(has_path(r.status)) << to_string(r.status) << ": " << r.message;
  ASSERT_FALSE(r.segments.empty());
  const test::PathReport rep = test::check_path(r, world, p.body, params, 0.01);
  EXPECT_TRUE(rep.collision_free) << "collision at t = " << rep.first_collision_t << " p = "
                                  << rep.first_collision_p.transpose();
  EXPECT_LE(rep.max_vel_axis, p.limits.max_vel + 1e-6);
  EXPECT_LE(rep.max_acc_axis, p.limits.max_acc + 1e-6);
  EXPECT_LE(rep.max_ground_dz, 1e-9);
  EXPECT_LE(rep.max_ground_vz, 1e-9);
  EXPECT_LE(rep.worst_heading_excess, 0.0);
  EXPECT_LE(rep.max_pos_jump, std::sqrt(3.0) * p.limits.max_vel * 0.01 * 1.05 + 1e-9);  // continuous (per-axis limit)
  // Starts at the start, ends at the goal (within tolerance) when successful.
  EXPECT_LE((rep.samples.front().p - p.start.p).norm(), 1e-9);
  if (r.status == PlanStatus::Success) {
    V3 g = p.goal.p;
    if (rep.samples.back().mode == Mode::Ground) g.z() = kGround;
    EXPECT_LE((rep.samples.back().p - g).norm(), p.goal.tolerance + 1e-9);
  }
  if (out) *out = rep;
}

// ---------------------------------------------------------------------------------------------
// Params and internals

TEST(HybridAStar, ParamsValidate) {
  HybridAStarParams p;
  EXPECT_TRUE(p.validate().is_ok());
  EXPECT_EQ(p.accel_samples, 5);
  EXPECT_DOUBLE_EQ(p.max_tau, 0.6);
  EXPECT_DOUBLE_EQ(p.lambda_heu, 1.0);
  EXPECT_DOUBLE_EQ(p.w_time, 10.0);
  EXPECT_EQ(p.pool_size, 100000u);
  p.max_tau = 0.0;
  EXPECT_NE(p.validate().message().find("max_tau"), std::string::npos);
  p = {};
  p.pool_size = 0;
  EXPECT_NE(p.validate().message().find("pool_size"), std::string::npos);
  p = {};
  p.energy.fly_power_w = -1.0;
  EXPECT_NE(p.validate().message().find("energy"), std::string::npos);
  p = {};
  p.ground_hysteresis = 0.2;
  EXPECT_FALSE(p.validate().is_ok());
  EXPECT_THROW(HybridAStar{p}, Error);
  p = {};
  EXPECT_EQ(p.escalation_expansions, 2000u);
  p.escalation_factor = 0.5;
  EXPECT_NE(p.validate().message().find("escalation_factor"), std::string::npos);
  p = {};
  p.max_lambda_heu = 0.5;  // below lambda_heu
  EXPECT_NE(p.validate().message().find("max_lambda_heu"), std::string::npos);
  p = {};
  EXPECT_TRUE(p.heading_aware_body);
  p.aerial_heading_tolerance = -0.1;
  EXPECT_NE(p.validate().message().find("aerial_heading_tolerance"), std::string::npos);
  p = {};
  p.ground_heading_margin = 0.01;  // below body_margin
  EXPECT_NE(p.validate().message().find("ground_heading_margin"), std::string::npos);
}

TEST(HybridAStar, QuarticRootsSatisfyTheEquation) {
  const double cases[][3] = {{-5.0, 2.0, 1.0}, {0.0, 0.0, -16.0}, {-10.0, 0.0, 9.0}, {3.0, -7.0, -20.0}, {-1, 0.5, -3}};
  for (const auto& c : cases) {
    double roots[4];
    const int n = detail::solve_depressed_quartic(c[0], c[1], c[2], roots);
    EXPECT_GE(n, 2);
    for (int i = 0; i < n; ++i) {
      const double x = roots[i];
      EXPECT_NEAR(((x * x + c[0]) * x + c[1]) * x + c[2], 0.0, 1e-7 * (1 + std::pow(std::abs(x), 4)));
    }
  }
}

TEST(HybridAStar, QuarticFindsEveryRealRootOfSeededQuartics) {
  // x^4 + p x^2 + q x + r from four real roots summing to zero (Vieta), over many scales.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const double scale = std::pow(10.0, (k % 7) - 3);
    double x[4] = {u(rng) * scale, u(rng) * scale, u(rng) * scale, 0.0};
    x[3] = -(x[0] + x[1] + x[2]);
    const double p = x[0] * x[1] + x[0] * x[2] + x[0] * x[3] + x[1] * x[2] + x[1] * x[3] + x[2] * x[3];
    const double q = -(x[0] * x[1] * x[2] + x[0] * x[1] * x[3] + x[0] * x[2] * x[3] + x[1] * x[2] * x[3]);
    const double r = x[0] * x[1] * x[2] * x[3];
    double roots[4];
    const int n = detail::solve_depressed_quartic(p, q, r, roots);
    ASSERT_EQ(n, 4) << "case " << k;
    for (const double want : x) {
      double err = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) err = std::min(err, std::abs(roots[i] - want));
      // Close roots are ill-conditioned (error ~ sqrt(eps) x their scale); distinct ones are tight.
      EXPECT_LE(err, 2e-6 * scale) << "case " << k << " root " << want;
    }
  }
}

TEST(HybridAStar, ObvpCostIsTheMinimumOverAdmissibleDurations) {
  const V3 p0(0, 0, 0), v0(1.0, -0.5, 0.2), p1(4.0, 2.0, 1.0), v1(0, 0, 0);
  const double rho = 20.0, vmax = 2.0;
  const detail::ObvpCost c = detail::obvp_cost(p0, v0, p1, v1, rho, vmax);
  const V3 dp = p1 - p0;
  const double t_bar = dp.lpNorm<Eigen::Infinity>() / (0.5 * vmax);
  auto J = [&](double T) {
    return 12 * dp.squaredNorm() / (T * T * T) - 12 * (v0 + v1).dot(dp) / (T * T) +
           4 * (v0.squaredNorm() + v0.dot(v1) + v1.squaredNorm()) / T + rho * T;
  };
  double best = std::numeric_limits<double>::infinity();
  for (double T = t_bar; T < 50.0; T += 1e-3) best = std::min(best, J(T));
  EXPECT_GE(c.duration, t_bar - 1e-12);
  EXPECT_NEAR(c.cost, J(c.duration), 1e-9);
  EXPECT_LE(c.cost, best + 1e-6);
  EXPECT_GE(c.cost, best - 1e-3);
}

// AGRNav's timeToIndex has no return statement (UB); ours returns the floor index.
TEST(HybridAStar, TimeToIndexReturnsTheFloorIndex) {
  EXPECT_EQ(detail::time_to_index(0.0, 0.0, 0.8), 0);
  EXPECT_EQ(detail::time_to_index(0.79, 0.0, 0.8), 0);
  EXPECT_EQ(detail::time_to_index(0.81, 0.0, 0.8), 1);
  EXPECT_EQ(detail::time_to_index(2.5, 0.5, 0.8), 2);
  EXPECT_EQ(detail::time_to_index(0.1, 0.5, 0.8), -1);
}

// TABV replaces the parent's penalty instead of accumulating energy (planner-spec §4.2). Our cost
// must grow with flight time; the tabv_compat baseline must reproduce TABV's rule.
TEST(HybridAStar, EnergyCostAccumulatesAlongAFlight) {
  HybridAStarParams p;
  const double tau = 0.6, effort = 0.0, h = 1.0;
  double g = 0.0, pen = 0.0;
  detail::EdgeCost one{};
  for (int i = 0; i < 10; ++i) {
    const detail::EdgeCost e = detail::edge_cost(p, g, pen, Mode::Aerial, Mode::Aerial, h, effort, tau);
    if (i == 0) one = e;
    g = e.g;
    pen = e.penalty;
  }
  const double per_step = p.w_time * tau + p.w_energy * p.energy.relative_power(Mode::Aerial) * tau;
  EXPECT_NEAR(one.g, per_step, 1e-9);
  EXPECT_NEAR(g, 10.0 * per_step, 1e-9);  // accumulates
  // A ground step is cheaper by the power ratio; a take-off adds the switch energy.
  const detail::EdgeCost ground = detail::edge_cost(p, 0, 0, Mode::Ground, Mode::Ground, 0.0, 0.0, tau);
  EXPECT_NEAR(ground.g, p.w_time * tau + p.w_energy * tau, 1e-9);
  const detail::EdgeCost up = detail::edge_cost(p, 0, 0, Mode::Ground, Mode::Aerial, 0.3, 0.0, tau);
  EXPECT_NEAR(up.g - one.g, p.w_energy * p.energy.takeoff_energy_j / p.energy.drive_power_w, 1e-9);
}

TEST(HybridAStar, TabvCompatPenaltyDoesNotAccumulate) {
  HybridAStarParams p;
  p.tabv_compat = true;
  const double tau = 0.6, h = 1.0;
  double g = 0.0, pen = 0.0;
  for (int i = 0; i < 10; ++i) {
    const detail::EdgeCost e = detail::edge_cost(p, g, pen, Mode::Aerial, Mode::Aerial, h, 0.0, tau);
    g = e.g;
    pen = e.penalty;
  }
  const double pen_expected = 20.0 * h / 2.0 + 10.0;  // 10 + 10 z
  EXPECT_NEAR(pen, pen_expected, 1e-12);
  EXPECT_NEAR(g, 10.0 * p.w_time * tau + pen_expected, 1e-9);  // penalty counted once
  // Landing removes it: the path cost forgets the flight.
  const detail::EdgeCost land = detail::edge_cost(p, g, pen, Mode::Aerial, Mode::Ground, 0.0, 0.0, tau);
  EXPECT_NEAR(land.g, 11.0 * p.w_time * tau, 1e-9);
  // Below ground_judge an aerial node has no penalty (TABV's slab rule).
  EXPECT_NEAR(detail::edge_cost(p, 0, 0, Mode::Aerial, Mode::Aerial, 0.05, 0.0, tau).penalty, 0.0, 0.0);
}

TEST(HybridAStar, SegmentsEvaluateContinuously) {
  PathSegment s;
  s.kind = SegmentKind::Unicycle;
  s.p0 = V3(1, 2, kGround);
  s.speed0 = 1.0;
  s.accel_lon = -1.0;  // stops at t = 1 and turns in place afterwards
  s.yaw0 = 0.3;
  s.yaw_rate = 0.8;
  s.duration = 1.5;
  // Numerical integration of the unicycle agrees with the closed form.
  V3 p = s.p0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double t = (i + 0.5) * s.duration / n;
    p += s.evaluate(t).v * (s.duration / n);
  }
  EXPECT_NEAR((p - s.end().p).norm(), 0.0, 1e-6);
  EXPECT_NEAR(s.end().v.norm(), 0.0, 1e-12);
  EXPECT_NEAR(s.end().yaw, 0.3 + 0.8 * 1.5, 1e-12);
  const PathSample mid = s.evaluate(0.5);
  EXPECT_NEAR(mid.v.norm(), 0.5, 1e-12);
  EXPECT_NEAR(std::atan2(mid.v.y(), mid.v.x()), 0.3 + 0.4, 1e-12);  // velocity along the heading
}

// A path whose first primitive is a take-off: its samples start in the start's mode, so the
// take-off is counted (it used to start in the first segment's mode and drop that switch).
TEST(HybridAStar, SamplesOfAPathThatTakesOffAtOnceCountTheTakeOff) {
  SearchResult r;
  r.status = PlanStatus::Success;
  PathSegment s;
  s.kind = SegmentKind::Polynomial;
  s.mode = Mode::Aerial;
  s.p0 = V3(0, 0, kGround);
  s.c2 = V3(0.5, 0.0, 1.0);  // accelerates forward and up
  s.duration = 1.0;
  r.segments = {s};
  PathSample start = s.evaluate(0.0);
  start.mode = Mode::Ground;
  r.path = {start, s.end()};
  const std::vector<PathSample> samples = r.sample(0.05);
  ASSERT_GE(samples.size(), 3u);
  EXPECT_EQ(samples.front().mode, Mode::Ground);
  EXPECT_EQ(samples[1].mode, Mode::Aerial);
  const EnergyBreakdown e = energy_breakdown(EnergyModel{}, samples);
  EXPECT_EQ(e.takeoffs, 1);
  EXPECT_EQ(e.landings, 0);
}

// ---------------------------------------------------------------------------------------------
// Searches on synthetic scenes, checked against the true world

TEST(HybridAStar, OpenFloorGivesAGroundPath) {
  const Scene sc = make_scene({}, kRegion);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6.5, 1.0, 0.0));  // 2D goal: z = 0
  HybridAStar planner;
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  test::PathReport rep;
  expect_valid_path(r, sc.world, p, planner.params(), &rep);
  EXPECT_EQ(rep.switches, 0);
  EXPECT_DOUBLE_EQ(rep.aerial_time, 0.0);
  for (const PathSample& s : rep.samples) EXPECT_EQ(s.mode, Mode::Ground);
  EXPECT_GT(r.stats.expansions, 0u);
  EXPECT_NEAR(r.stats.energy.fly_time_s, 0.0, 1e-12);
  EXPECT_NEAR(r.stats.energy_j, r.duration() * 251.45, 1e-6 * r.duration() * 251.45 + 1.0);
}

TEST(HybridAStar, StartsAlongTheHeadingOrTurnsInPlace) {
  // Start facing away from the goal: the robot must not slide; it turns in place or drives round.
  const Scene sc = make_scene({}, kRegion);
  PlanningProblem p = ground_problem(*sc.grid, V3(2, 0, kGround), V3(6, 0, kGround));
  p.start.yaw = 3.14159265358979;  // facing -x
  HybridAStar planner;
  const SearchResult r = planner.search(p);
  expect_valid_path(r, sc.world, p, planner.params());
  const std::vector<PathSample> s = r.sample(0.01);
  // The first motion is along the start heading (within the heading rule) or after a turn at rest.
  for (const PathSample& q : s) {
    if (q.v.head<2>().norm() <= planner.params().stopped_speed) continue;
    const double dyaw = std::remainder(std::atan2(q.v.y(), q.v.x()) - 3.14159265358979, 2 * 3.14159265358979);
    const double allowed = std::max(planner.params().max_yaw_rate, planner.params().turn_in_place_rate) * q.t + 0.06;
    EXPECT_LE(std::abs(dyaw), allowed) << "t = " << q.t;
    break;
  }
}

TEST(HybridAStar, DrivesAroundAWallItCanPass) {
  const Scene sc = make_scene({{V3(2.9, -1.0, 0.0), V3(3.1, 1.0, 1.5)}}, kRegion);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  HybridAStar planner;
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  test::PathReport rep;
  expect_valid_path(r, sc.world, p, planner.params(), &rep);
  EXPECT_EQ(rep.switches, 0);
  EXPECT_DOUBLE_EQ(rep.aerial_time, 0.0);
  EXPECT_NEAR(rep.max_z, kGround, 1e-9);
}

// Walls up to the ceiling leave a 0.7 m gap: the robot (0.4 m wide, 0.57 m across the diagonal)
// drives through it lengthwise; a search that checks the body at any yaw finds no way.
TEST(HybridAStar, DrivesLengthwiseThroughAGapTheAnyYawBoxDoesNotFit) {
  const Scene sc = make_scene({{V3(2.9, -3.0, 0.0), V3(3.4, -0.35, 2.6)}, {V3(2.9, 0.35, 0.0), V3(3.4, 3.0, 2.6)}},
                              kRegion);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  HybridAStar planner;
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  test::PathReport rep;
  expect_valid_path(r, sc.world, p, planner.params(), &rep);
  EXPECT_DOUBLE_EQ(rep.aerial_time, 0.0);

  HybridAStarParams any_yaw;
  any_yaw.heading_aware_body = false;
  any_yaw.allow_flight = false;  // (the walls reach the ceiling; exhausting the air takes seconds)
  HybridAStar blind(any_yaw);
  EXPECT_EQ(blind.search(p).status, PlanStatus::GoalUnreachable);
}

TEST(HybridAStar, FliesOverAFullWidthBarrierAndLands) {
  const Scene sc = make_scene({{V3(2.9, -4.0, 0.0), V3(3.1, 4.0, 1.0)}}, kRegion);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  // The figures below are the any-yaw body check's. With heading_aware_body the search flies a
  // little closer over the barrier and ends with an aerial descent onto the goal (3.6 s of
  // flight, no landing primitive: the trajectory's height judge makes the end ground).
  HybridAStarParams any_yaw;
  any_yaw.heading_aware_body = false;
  HybridAStar planner(any_yaw);
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  test::PathReport rep;
  expect_valid_path(r, sc.world, p, planner.params(), &rep);
  EXPECT_GT(rep.max_z, 1.0 + 0.1);  // the body clears the 1 m barrier
  EXPECT_EQ(r.stats.energy.takeoffs, 1);
  EXPECT_EQ(r.stats.energy.landings, 1);
  EXPECT_EQ(rep.samples.back().mode, Mode::Ground);
  EXPECT_GT(rep.ground_time, 0.0);
  // It flies only over the barrier (climb and descent of ~1 m each take >= 2.2 s at 3 m/s^2):
  // 3.0 s of flight and 4.9 kJ. Where it lands is the search's choice: lambda_heu 2 landed at
  // x 4.9 but flew 4.2 s on a longer route (6.2 kJ), lambda_heu 1 lands at x 5.8.
  double landed_x = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < rep.samples.size(); ++i)
    if (rep.samples[i - 1].mode == Mode::Aerial && rep.samples[i].mode == Mode::Ground) landed_x = rep.samples[i].p.x();
  EXPECT_LT(landed_x, 6.0 - 0.1);
  EXPECT_LE(rep.aerial_time, 3.5);
  EXPECT_LT(r.stats.energy_j, 5500.0);
}

TEST(HybridAStar, DrivingAroundCostsLessEnergyThanForcedFlight) {
  const Scene around = make_scene({{V3(2.9, -1.0, 0.0), V3(3.1, 1.0, 1.0)}}, kRegion);
  const Scene over = make_scene({{V3(2.9, -4.0, 0.0), V3(3.1, 4.0, 1.0)}}, kRegion);
  HybridAStar planner;
  const SearchResult ra = planner.search(ground_problem(*around.grid, V3(0, 0, kGround), V3(6, 0, kGround)));
  const SearchResult ro = planner.search(ground_problem(*over.grid, V3(0, 0, kGround), V3(6, 0, kGround)));
  ASSERT_EQ(ra.status, PlanStatus::Success) << ra.message;
  ASSERT_EQ(ro.status, PlanStatus::Success) << ro.message;
  EXPECT_EQ(ra.stats.energy.takeoffs, 0);
  EXPECT_EQ(ro.stats.energy.takeoffs, 1);
  const EnergyModel e;
  EXPECT_LT(trajectory_energy(e, ra.sample(0.05)), trajectory_energy(e, ro.sample(0.05)));
  EXPECT_LT(ra.stats.energy_j, ro.stats.energy_j);
}

// The barrier scene needs more than 3000 nodes at lambda_heu 1 (~4600 at 2) and ~1700 at 5 or
// more: with a 3000-node pool only the escalated search finds the path (the corridor's
// seconds-long searches, in small).
TEST(HybridAStar, EscalationRestartsAHardSearchGreedier) {
  const Scene sc = make_scene({{V3(2.9, -4.0, 0.0), V3(3.1, 4.0, 1.0)}}, kRegion);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  HybridAStarParams params;
  params.pool_size = 3000;
  params.escalation_expansions = 0;
  params.ground_distance_heuristic = false;  // the escalation alone (the bound changes this search)
  params.heading_aware_body = false;         // (the node counts above are the any-yaw check's)
  const SearchResult fixed = HybridAStar(params).search(p);
  EXPECT_EQ(fixed.status, PlanStatus::PoolExhausted) << fixed.message;
  EXPECT_EQ(fixed.stats.escalations, 0);
  EXPECT_DOUBLE_EQ(fixed.stats.lambda_heu, 1.0);

  params.escalation_expansions = 200;
  HybridAStar planner(params);
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  EXPECT_EQ(r.stats.escalations, 3);  // 1 -> 2.5 -> 6.25 -> 12.5 (max_lambda_heu), then no more
  EXPECT_DOUBLE_EQ(r.stats.lambda_heu, 12.5);
  EXPECT_GT(r.stats.expansions, 2 * params.escalation_expansions);  // counts every round
  EXPECT_LE(r.stats.nodes_allocated, params.pool_size);             // the last round's nodes
  expect_valid_path(r, sc.world, p, planner.params());
}

TEST(HybridAStar, EasySearchesNeverEscalate) {
  const Scene sc = make_scene({{V3(2.9, -1.0, 0.0), V3(3.1, 1.0, 1.5)}}, kRegion);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  HybridAStarParams params;
  params.escalation_expansions = 0;
  const SearchResult fixed = HybridAStar(params).search(p);
  params.escalation_expansions = 200;
  const SearchResult r = HybridAStar(params).search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  ASSERT_LT(fixed.stats.expansions, 200u);
  EXPECT_EQ(r.stats.escalations, 0);
  EXPECT_DOUBLE_EQ(r.stats.lambda_heu, 1.0);
  EXPECT_EQ(r.stats.expansions, fixed.stats.expansions);
  EXPECT_DOUBLE_EQ(r.stats.best_cost, fixed.stats.best_cost);
}

TEST(HybridAStar, AerialStartAndAerialGoal) {
  const Scene sc = make_scene({{V3(2.9, -4.0, 0.0), V3(3.1, 4.0, 1.0)}}, kRegion);
  PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, 1.5), V3(6, 0, 1.5));
  p.start.mode = Mode::Aerial;
  p.goal.mode = Mode::Aerial;
  HybridAStar planner;
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  expect_valid_path(r, sc.world, p, planner.params());
  EXPECT_EQ(r.path.back().mode, Mode::Aerial);
}

// From 1.2 m/s the 0.6 s primitives change an axis' speed in 0.9 m/s steps, so 2.1 m/s is over
// the limit; a primitive that would pass the limit ends at it instead of being dropped, and the
// path speeds up to the limit (before, it cruised at 1.2 m/s: the corridor flights did).
TEST(HybridAStar, PathsSpeedUpToTheLimitFromAnyStartSpeed) {
  const Scene sc = make_scene({}, Aabb{V3(-1, -3, 0), V3(14, 3, 2.6)});
  for (const Mode mode : {Mode::Aerial, Mode::Ground}) {
    const double z = mode == Mode::Aerial ? 1.5 : kGround;
    PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, z), V3(13, 0, z));
    p.start.mode = mode;
    p.goal.mode = mode;
    p.start.v = V3(1.2, 0.0, 0.0);
    HybridAStarParams params;
    params.allow_flight = mode == Mode::Aerial;
    HybridAStar planner(params);
    const SearchResult r = planner.search(p);
    ASSERT_EQ(r.status, PlanStatus::ApproximateSuccess) << r.message;
    test::PathReport rep;
    expect_valid_path(r, sc.world, p, planner.params(), &rep);
    EXPECT_GE(rep.max_vel_axis, 0.95 * p.limits.max_vel) << to_string(mode);
  }
}

// A walled corridor whose map ends 6.4 m ahead, the goal 13 m ahead: the 7.5 m horizon ring lies
// outside the map, where nodes do not fit, so it could only be reached around the walls or not
// at all (the camera trials explored the whole window for 1-2 s per plan). The horizon now ends
// where the line to the goal leaves the map.
TEST(HybridAStar, HorizonEndsWhereTheMapEndsTowardsTheGoal) {
  const Aabb region{V3(-1.0, -3.0, 0.0), V3(6.4, 3.0, 2.6)};
  const Scene sc = make_scene({{V3(-1.0, 1.5, 0.0), V3(6.4, 1.6, 2.6)},
                               {V3(-1.0, -1.6, 0.0), V3(6.4, -1.5, 2.6)},
                               {V3(2.9, -1.5, 0.0), V3(3.1, 1.5, 1.0)}},
                              region);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(13, 0, kGround));
  HybridAStar planner;
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::ApproximateSuccess) << r.message;
  EXPECT_TRUE(r.stats.reached_horizon);
  EXPECT_LT(r.stats.horizon, planner.params().horizon);
  EXPECT_GT(r.stats.horizon, 5.5);
  EXPECT_EQ(r.stats.escalations, 0);
  expect_valid_path(r, sc.world, p, planner.params());
  const V3 end = r.path.back().p;
  EXPECT_GT(end.x(), 5.0);
  EXPECT_LT(std::abs(end.y()), 1.5);
  // A goal inside the map keeps the full horizon.
  const SearchResult near = planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(5, 0, kGround)));
  EXPECT_DOUBLE_EQ(near.stats.horizon, planner.params().horizon);
}

// Blocked ahead (a full-height wall across the corridor), open behind: the horizon ring is
// reachable only away from the goal. Ending there would send the robot back the way it came, so
// the search must not report it as reaching the horizon.
TEST(HybridAStar, TheHorizonIsNeverReachedAwayFromTheGoal) {
  const Aabb region{V3(-4.0, -1.0, 0.0), V3(2.0, 1.0, 2.6)};
  const Scene sc = make_scene({{V3(0.3, -1.0, 0.0), V3(0.5, 1.0, 2.6)}}, region);
  HybridAStarParams params;
  params.horizon = 2.0;
  HybridAStar planner(params);
  const PlanningProblem p = ground_problem(*sc.grid, V3(-0.5, 0, kGround), V3(1.8, 0, kGround));
  const SearchResult r = planner.search(p);
  EXPECT_EQ(r.status, PlanStatus::GoalUnreachable) << r.message;
  EXPECT_FALSE(r.stats.reached_horizon);
  // Without the wall the same search ends towards the goal.
  const Scene open = make_scene({}, region);
  const SearchResult ro = planner.search(ground_problem(*open.grid, V3(-0.5, 0, kGround), V3(1.8, 0, kGround)));
  ASSERT_TRUE(has_path(ro.status)) << ro.message;
  EXPECT_GT(ro.path.back().p.x(), 0.4);
  // Fast-Planner's rule (any node on the ring) ends somewhere on the ring, no nearer the goal.
  params.horizon_towards_goal = false;
  HybridAStar fp(params);
  const SearchResult rf = fp.search(p);
  ASSERT_EQ(rf.status, PlanStatus::ApproximateSuccess) << rf.message;
  EXPECT_GT((p.goal.p - rf.path.back().p).norm(), (p.goal.p - p.start.p).norm() - 0.5 * params.horizon);
}

// Bounds narrower than two horizon bands (a corridor 1.6 m wide, as a geofence makes it): the
// start lies inside the band on y. The horizon ends where the line to the goal leaves the bounds
// in x; before, a start in the band gave the full 7.5 m horizon, beyond the bounds, and the
// search explored every reachable node (open set empty).
TEST(HybridAStar, TheHorizonEndsAtTheBoundsAcrossANarrowMap) {
  const Aabb region{V3(-1.0, -0.8, 0.0), V3(5.0, 0.8, 2.6)};
  const Scene sc = make_scene({}, region);
  HybridAStar planner;
  const SearchResult r = planner.search(ground_problem(*sc.grid, V3(0.0, 0.0, kGround), V3(20.0, 0.0, kGround)));
  ASSERT_EQ(r.status, PlanStatus::ApproximateSuccess) << r.message;
  EXPECT_TRUE(r.stats.reached_horizon);
  EXPECT_LT(r.stats.horizon, 5.0);
  EXPECT_GT(r.path.back().p.x(), 2.0);
  EXPECT_LT(r.stats.expansions, 2000u);
}

// A hovering start boxed in 0.2 m from every wall: no 0.6 s primitive from rest (0.27 m or more)
// fits, so the open set empties at once; the search then tries half-duration primitives before
// it gives up. (The closed loop's case, a pocket after an emergency stop, has an exit; this box
// has none, so the result stays GoalUnreachable.)
TEST(HybridAStar, ABoxedInStartIsSearchedAgainWithShorterPrimitives) {
  const V3 c(3.0, 0.0, 1.2);
  const V3 reach = detail::body_reach(RobotBody{}, HybridAStarParams{}.body_margin);
  const V3 in = reach + V3::Constant(0.2 + 0.1);  // + one cell of map inflation
  std::vector<BoxSpec> walls;
  for (int a = 0; a < 3; ++a)
    for (double s : {-1.0, 1.0}) {
      V3 lo = c - in - V3::Constant(0.1), hi = c + in + V3::Constant(0.1);
      if (s < 0) hi[a] = c[a] - in[a];
      else lo[a] = c[a] + in[a];
      walls.push_back({lo, hi});
    }
  const Scene sc = make_scene(walls, kRegion);
  PlanningProblem p = ground_problem(*sc.grid, c, V3(6, 0, kGround));
  p.start.mode = Mode::Aerial;
  HybridAStarParams params;
  params.boxed_in_expansions = 0;
  const SearchResult once = HybridAStar(params).search(p);
  ASSERT_EQ(once.status, PlanStatus::GoalUnreachable) << once.message;
  EXPECT_FALSE(once.stats.boxed_in_retry);
  HybridAStar planner;
  const SearchResult r = planner.search(p);
  EXPECT_EQ(r.status, PlanStatus::GoalUnreachable) << r.message;
  EXPECT_TRUE(r.stats.boxed_in_retry);
  EXPECT_GT(r.stats.expansions, once.stats.expansions);  // the half-duration children fit
  // An open start never retries.
  const SearchResult open = planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(1.5, 0, kGround)));
  EXPECT_FALSE(open.stats.boxed_in_retry);
}

// Fast-Planner#185: without a shot the end velocity was taken from the root node.
TEST(HybridAStar, EndVelocityIsTheLastNodesNotTheRoots) {
  const Scene sc = make_scene({}, Aabb{V3(-1, -3, 0), V3(14, 3, 2.6)});
  PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(13, 0, kGround));
  p.start.v = V3(0.0, 0.0, 0.0);
  HybridAStarParams params;
  params.horizon = 4.0;  // the goal is beyond: stop at the horizon
  HybridAStar planner(params);
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::ApproximateSuccess) << r.message;
  EXPECT_TRUE(r.stats.reached_horizon);
  EXPECT_FALSE(r.stats.shot);
  expect_valid_path(r, sc.world, p, params);
  const PathSample end = r.segments.back().end();
  EXPECT_LE((r.path.back().v - end.v).norm(), 1e-12);
  EXPECT_GT(r.path.back().v.norm(), 0.1);  // moving at the horizon, unlike the root (at rest)
  EXPECT_GE((r.path.back().p - p.start.p).norm(), 4.0);
}

TEST(HybridAStar, SampleIncludesTheEndAndMatchesThePath) {
  const Scene sc = make_scene({}, kRegion);
  HybridAStar planner;
  const SearchResult r = planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(3, 0, kGround)));
  ASSERT_EQ(r.status, PlanStatus::Success);
  const std::vector<PathSample> s = r.sample(0.1);
  ASSERT_GE(s.size(), 2u);
  EXPECT_NEAR(s.back().t, r.duration(), 1e-9);
  EXPECT_LE((s.back().p - r.path.back().p).norm(), 1e-9);
  EXPECT_EQ(r.sample(0.0).size(), r.path.size());
  for (std::size_t i = 1; i < s.size(); ++i) EXPECT_GT(s[i].t, s[i - 1].t);
}

// ---------------------------------------------------------------------------------------------
// Outcomes

TEST(HybridAStar, StartInCollision) {
  const Scene sc = make_scene({{V3(-0.3, -0.3, 0.0), V3(0.3, 0.3, 1.0)}}, kRegion);
  HybridAStar planner;
  const SearchResult r = planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround)));
  EXPECT_EQ(r.status, PlanStatus::StartInCollision) << r.message;
  EXPECT_TRUE(r.path.empty());
}

TEST(HybridAStar, GoalInCollision) {
  const Scene sc = make_scene({{V3(5.7, -0.3, 0.0), V3(6.3, 0.3, 1.0)}}, kRegion);
  HybridAStar planner;
  const SearchResult r = planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround)));
  EXPECT_EQ(r.status, PlanStatus::GoalInCollision) << r.message;
}

TEST(HybridAStar, EnclosedStartIsUnreachable) {
  // A closed box around the start (walls up to the 2.5 m ceiling).
  const Aabb region{V3(-2, -2, 0), V3(4, 2, 2.6)};
  const Scene sc = make_scene({{V3(-1.2, -1.2, 0), V3(1.2, -1.0, 2.6)},
                               {V3(-1.2, 1.0, 0), V3(1.2, 1.2, 2.6)},
                               {V3(-1.2, -1.2, 0), V3(-1.0, 1.2, 2.6)},
                               {V3(1.0, -1.2, 0), V3(1.2, 1.2, 2.6)}},
                              region);
  HybridAStar planner;
  const SearchResult r = planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(3, 0, kGround)));
  EXPECT_EQ(r.status, PlanStatus::GoalUnreachable) << r.message;
  EXPECT_GT(r.stats.expansions, 1u);
}

TEST(HybridAStar, NaNInputIsInvalid) {
  const Scene sc = make_scene({}, kRegion);
  HybridAStar planner;
  PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  p.goal.p.x() = std::numeric_limits<double>::quiet_NaN();
  SearchResult r = planner.search(p);
  EXPECT_EQ(r.status, PlanStatus::InvalidInput);
  EXPECT_NE(r.message.find("goal.p"), std::string::npos);
  p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  p.start.v.x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(planner.search(p).status, PlanStatus::InvalidInput);
  p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  p.map = nullptr;
  EXPECT_EQ(planner.search(p).status, PlanStatus::InvalidInput);
  // A Ground start far above the floor is inconsistent.
  p = ground_problem(*sc.grid, V3(0, 0, 1.0), V3(6, 0, kGround));
  EXPECT_EQ(planner.search(p).status, PlanStatus::InvalidInput);
}

TEST(HybridAStar, TinyPoolIsExhausted) {
  const Scene sc = make_scene({}, kRegion);
  HybridAStarParams params;
  params.pool_size = 20;
  HybridAStar planner(params);
  const SearchResult r = planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround)));
  EXPECT_EQ(r.status, PlanStatus::PoolExhausted) << r.message;
  EXPECT_EQ(r.stats.nodes_allocated, 20u);
  EXPECT_TRUE(r.path.empty());
}

// The pool grows as a search uses it (only its address space is taken up front): a flood that
// needs more nodes than the first growth step ends the same with a pool just large enough, and
// with one node fewer stops exactly at the cap; the same planner searches again identically.
TEST(HybridAStar, ThePoolGrowsToItsCapAndNoFurther) {
  // A wall across the whole region, up to the ceiling, before the goal: the ground floods.
  const Aabb region{V3(-6.0, -3.0, 0.0), V3(7.0, 3.0, 2.6)};
  const Scene sc = make_scene({{V3(4.8, -3.0, 0.0), V3(5.2, 3.0, 2.6)}}, region);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  HybridAStarParams params;
  params.allow_flight = false;
  HybridAStar big(params);
  const SearchResult flood = big.search(p);
  ASSERT_EQ(flood.status, PlanStatus::GoalUnreachable) << flood.message;
  const std::size_t used = flood.stats.nodes_allocated;
  ASSERT_GT(used, 5000u);  // past the pool's first growth step (4096 nodes)

  params.pool_size = used;
  HybridAStar exact(params);
  for (int round = 0; round < 2; ++round) {
    const SearchResult r = exact.search(p);
    EXPECT_EQ(r.status, PlanStatus::GoalUnreachable) << r.message;
    EXPECT_EQ(r.stats.nodes_allocated, used);
    EXPECT_EQ(r.stats.expansions, flood.stats.expansions);
  }
  params.pool_size = used - 1;
  HybridAStar short_pool(params);
  const SearchResult r = short_pool.search(p);
  EXPECT_EQ(r.status, PlanStatus::PoolExhausted) << r.message;
  EXPECT_EQ(r.stats.nodes_allocated, used - 1);
}

TEST(HybridAStar, ZeroDeadlineTimesOut) {
  const Scene sc = make_scene({}, kRegion);
  HybridAStar planner;
  const SearchResult r =
      planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround)), Termination::after(0.0));
  EXPECT_EQ(r.status, PlanStatus::Timeout) << r.message;
  EXPECT_TRUE(r.path.empty());
}

TEST(HybridAStar, RaisedCancelFlagCancels) {
  const Scene sc = make_scene({}, kRegion);
  HybridAStar planner;
  std::atomic<bool> cancel{true};
  const SearchResult r =
      planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround)), Termination::never(&cancel));
  EXPECT_EQ(r.status, PlanStatus::Cancelled);
}

TEST(HybridAStar, GroundOnlyRobotCannotCrossABarrier) {
  const Aabb region{V3(-1, -1.5, 0), V3(5, 1.5, 2.6)};
  const Scene sc = make_scene({{V3(1.9, -2.0, 0.0), V3(2.1, 2.0, 1.0)}}, region);
  HybridAStarParams params;
  params.allow_flight = false;
  HybridAStar planner(params);
  const SearchResult r = planner.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(4, 0, kGround)));
  EXPECT_EQ(r.status, PlanStatus::GoalUnreachable) << r.message;
  HybridAStar flyer;
  EXPECT_EQ(flyer.search(ground_problem(*sc.grid, V3(0, 0, kGround), V3(4, 0, kGround))).status,
            PlanStatus::Success);
}

TEST(HybridAStar, UnknownCellsBlockOnlyWhenAskedTo) {
  const Scene sc = make_scene({}, kRegion);
  sc.grid->fill_box(V3(2.5, -3.0, 0.0), V3(3.5, 3.0, 2.6), map::CellState::Unknown);
  sc.grid->finalize();
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  HybridAStar optimistic;
  EXPECT_EQ(optimistic.search(p).status, PlanStatus::Success);
  HybridAStarParams params;
  params.unknown_is_occupied = true;
  HybridAStar cautious(params);
  EXPECT_NE(cautious.search(p).status, PlanStatus::Success);
}

// A full-width barrier 1.3 m ahead, so the robot must take off near the start, with the space
// above the floor on the right half before it unseen (a forward camera's blind side). The goal
// lies to the right: the optimistic search climbs straight through the unseen half, the default
// one through the seen half. Between side walls with the whole approach unseen no path stays in
// seen space, and the search falls back to treating unknown as free rather than failing.
TEST(HybridAStar, TakeOffsClimbThroughSeenSpaceNearTheStart) {
  const Scene sc = make_scene({{V3(1.3, -3.0, 0.0), V3(1.5, 3.0, 1.0)}}, kRegion);
  sc.grid->fill_box(V3(0.4, -3.0, 0.35), V3(1.3, 0.0, 2.6), map::CellState::Unknown);
  sc.grid->finalize();
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(5, -2, kGround));
  const double near = HybridAStarParams{}.unknown_near_radius;
  ASSERT_GT(near, 1.3);
  // Path samples within the near field whose centre cell is unseen.
  auto unseen_samples = [&](const SearchResult& r) {
    int n = 0;
    for (const PathSample& s : r.sample(0.02))
      if ((s.p - p.start.p).head<2>().lpNorm<Eigen::Infinity>() < near &&
          sc.grid->state(s.p) == map::CellState::Unknown)
        ++n;
    return n;
  };
  HybridAStarParams optimistic_params;
  optimistic_params.unknown_near_radius = 0.0;
  optimistic_params.heading_aware_body = false;  // (the premise holds for the any-yaw path; the heading-aware one misses the patch here)
  HybridAStar optimistic(optimistic_params);
  const SearchResult ro = optimistic.search(p);
  ASSERT_EQ(ro.status, PlanStatus::Success) << ro.message;
  EXPECT_GT(unseen_samples(ro), 0);

  HybridAStar planner;
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  EXPECT_FALSE(r.stats.unknown_near_fallback);
  EXPECT_EQ(unseen_samples(r), 0);
  expect_valid_path(r, sc.world, p, planner.params());

  // Between side walls (no leaving the near field sideways) with the whole approach unseen.
  const Scene blind = make_scene({{V3(1.3, -3.0, 0.0), V3(1.5, 3.0, 1.0)},
                                  {V3(-1.0, 1.0, 0.0), V3(8.0, 1.2, 2.6)},
                                  {V3(-1.0, -1.2, 0.0), V3(8.0, -1.0, 2.6)}},
                                 kRegion);
  blind.grid->fill_box(V3(0.4, -1.0, 0.35), V3(1.3, 1.0, 2.6), map::CellState::Unknown);
  blind.grid->finalize();
  const SearchResult rb = planner.search(ground_problem(*blind.grid, V3(0, 0, kGround), V3(5, 0, kGround)));
  ASSERT_EQ(rb.status, PlanStatus::Success) << rb.message;
  EXPECT_TRUE(rb.stats.unknown_near_fallback);
}

// On the floor with an unseen block straight ahead, inside the near field, and the goal beyond
// it: by default the search drives straight through the unseen cells (EGO's optimism); with
// unknown_near_at_ground it drives round them through seen space.
TEST(HybridAStar, DrivesThroughSeenSpaceNearTheStartWhenAskedTo) {
  const Scene sc = make_scene({}, kRegion);
  sc.grid->fill_box(V3(0.5, -0.6, 0.0), V3(1.3, 0.6, 2.6), map::CellState::Unknown);
  sc.grid->finalize();
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(3, 0, kGround));
  const double near = HybridAStarParams{}.unknown_near_radius;
  ASSERT_GT(near, 1.3);
  const Eigen::Vector2d half = detail::body_half_extents(RobotBody{}, HybridAStarParams{}.body_margin);
  // Path samples whose centre cell is unseen.
  auto unseen_samples = [&](const SearchResult& r) {
    int n = 0;
    for (const PathSample& s : r.sample(0.02))
      if (sc.grid->state(s.p) == map::CellState::Unknown) ++n;
    return n;
  };
  HybridAStar by_default;
  const SearchResult rd = by_default.search(p);
  ASSERT_EQ(rd.status, PlanStatus::Success) << rd.message;
  EXPECT_GT(unseen_samples(rd), 0) << "the premise: the default drives through the unseen block";

  HybridAStarParams params;
  params.unknown_near_at_ground = true;
  HybridAStar seen_only(params);
  const SearchResult r = seen_only.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  EXPECT_FALSE(r.stats.unknown_near_fallback);
  EXPECT_EQ(unseen_samples(r), 0);
  for (const PathSample& s : r.sample(0.02)) {
    EXPECT_EQ(s.mode, Mode::Ground);
    const Eigen::Vector2d reach = detail::reach_at_yaw(half, s.yaw);  // the body's box at its heading
    if (s.p.x() > 0.5 - reach.x() && s.p.x() < 1.3 + reach.x()) {
      EXPECT_GE(std::abs(s.p.y()), 0.6 + reach.y() - 0.1) << "its body box stays out of the block (one cell of rounding)";
    }
  }
  expect_valid_path(r, sc.world, p, params);
}

// Hovering 0.8 m up with the floor below and 1.2 m ahead unseen (a forward camera never sees
// what lies under the robot), the goal in that patch: the default search touches down only
// where the driving body's box is seen (then drives back); without the rule the body's box at
// touchdown reaches into the unseen patch.
TEST(HybridAStar, LandsNearTheStartOnlyOnSeenFloor) {
  const Scene sc = make_scene({}, kRegion);
  sc.grid->fill_box(V3(-1.0, -3.0, 0.0), V3(1.2, 3.0, 0.4), map::CellState::Unknown);
  sc.grid->finalize();
  PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, 0.9), V3(0.8, 0, kGround));
  p.start.mode = Mode::Aerial;
  const auto touchdown = [](const SearchResult& r) {
    for (const PathSample& s : r.sample(0.02))
      if (s.mode == Mode::Ground) return s.p;
    return V3(V3::Constant(std::nan("")));
  };
  HybridAStarParams blind_params;
  blind_params.landing_needs_seen_floor = false;
  HybridAStar blind(blind_params);
  const SearchResult rb = blind.search(p);
  ASSERT_EQ(rb.status, PlanStatus::Success) << rb.message;
  const V3 tb = touchdown(rb);
  HybridAStar planner;
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  const V3 t = touchdown(r);
  const double reach = detail::body_reach(RobotBody{}, planner.params().body_margin).x();
  EXPECT_LT(tb.x() - reach, 1.2) << "the premise: without the rule it lands on unseen floor";
  EXPECT_GE(t.x() - reach, 1.2 - 0.1) << "its body box meets no unseen cell (one cell of rounding)";
  expect_valid_path(r, sc.world, p, planner.params());
}

// Flying at 2 m with the space below and ahead unseen up to 1.7 m (a forward camera looks over
// it), the goal on the seen floor past it: by default (unknown_near_below_in_flight) the rule
// covers that space and the search turns back to descend behind the robot (the in-flight loops
// of the corridor); without it the search descends straight through. Unseen space above the
// start's height blocks either way.
TEST(HybridAStar, InFlightTheSeenSpaceRuleTurnsDescentsBackUnlessItSparesTheSpaceBelow) {
  const Scene sc = make_scene({}, kRegion);
  const V3 lo(0.4, -3.0, 0.35), hi(1.2, 3.0, 1.7);
  sc.grid->fill_box(lo, hi, map::CellState::Unknown);
  sc.grid->finalize();
  PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, 2.0), V3(1.4, 0, kGround));
  p.start.mode = Mode::Aerial;
  const double reach_xy = detail::body_reach(RobotBody{}, HybridAStarParams{}.body_margin).x();
  // Flying samples whose body box (grown by the margin) meets the unseen block (driving under
  // it is allowed either way: the rule starts above the driving body).
  const auto in_block = [&](const SearchResult& r) {
    int n = 0;
    for (const PathSample& s : r.sample(0.02))
      if (s.mode == Mode::Aerial && s.p.x() + reach_xy > lo.x() && s.p.x() - reach_xy < hi.x() &&
          s.p.z() > lo.z() && s.p.z() < hi.z())
        ++n;
    return n;
  };
  const auto min_x = [](const SearchResult& r) {
    double m = 0.0;
    for (const PathSample& s : r.sample(0.02)) m = std::min(m, s.p.x());
    return m;
  };
  HybridAStarParams below_params;
  below_params.unknown_near_below_in_flight = false;
  HybridAStar planner(below_params);
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  EXPECT_FALSE(r.stats.unknown_near_fallback);
  EXPECT_GT(in_block(r), 0) << "descends through the unseen space below";
  EXPECT_GT(min_x(r), -0.05) << "straight on";
  expect_valid_path(r, sc.world, p, planner.params());

  HybridAStar strict;
  const SearchResult rs = strict.search(p);
  ASSERT_EQ(rs.status, PlanStatus::Success) << rs.message;
  EXPECT_FALSE(rs.stats.unknown_near_fallback);
  EXPECT_EQ(in_block(rs), 0) << "its flying body box stays out of the block";
  EXPECT_LT(min_x(rs), -0.3) << "it turns back to descend over the seen floor behind";
  EXPECT_LT(r.stats.best_cost, rs.stats.best_cost) << "the way round costs more";

  // The same block above the start: blocked in flight too, so the path goes under it.
  const Scene above = make_scene({}, kRegion);
  above.grid->fill_box(V3(0.4, -3.0, 1.1), V3(1.2, 3.0, 2.6), map::CellState::Unknown);
  above.grid->finalize();
  PlanningProblem q = ground_problem(*above.grid, V3(0, 0, 0.9), V3(1.8, 0, kGround));
  q.start.mode = Mode::Aerial;
  q.goal.mode = Mode::Aerial;
  q.goal.p.z() = 2.2;
  const SearchResult ra = planner.search(q);
  ASSERT_EQ(ra.status, PlanStatus::Success) << ra.message;
  EXPECT_FALSE(ra.stats.unknown_near_fallback);
  for (const PathSample& s : ra.sample(0.02))
    if (s.p.x() + reach_xy > 0.4 + 0.1 && s.p.x() - reach_xy < 1.2 - 0.1) {
      EXPECT_LT(s.p.z(), 1.1) << "under the unseen block at x = " << s.p.x();
    }
}

TEST(HybridAStar, TabvCompatStillFindsAPath) {
  const Scene sc = make_scene({{V3(2.9, -4.0, 0.0), V3(3.1, 4.0, 1.0)}}, kRegion);
  const PlanningProblem p = ground_problem(*sc.grid, V3(0, 0, kGround), V3(6, 0, kGround));
  HybridAStarParams params;
  params.tabv_compat = true;
  HybridAStar planner(params);
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message;
  expect_valid_path(r, sc.world, p, params);
}

// ---------------------------------------------------------------------------------------------
// Seeded simulator worlds (ground truth through a LocalMap)

TEST(HybridAStar, RoomWorldFliesOverTheBarrier) {
  const std::uint64_t seed = test::test_seed(7);
  SCOPED_TRACE(testing::Message() << "HENAV_TEST_SEED=" << seed);
  const sim::World world = sim::generate_world(sim::WorldKind::Room, seed);
  const V3 start = world.start();
  // A goal on the floor just past the barrier (x = 0), the first free spot near the start's y.
  RobotBody big;
  big.box_size = V3(0.8, 0.8, 0.2);
  V3 goal(1.2, start.y(), kGround);
  for (double dy = 0.0; dy < 5.0; dy += 0.1) {
    bool found = false;
    for (double sgn : {1.0, -1.0}) {
      const V3 g(1.2, start.y() + sgn * dy, kGround);
      if (!world.collides(big, Pose::from_xyz_yaw(g, 0.0))) {
        goal = g;
        found = true;
        break;
      }
    }
    if (found) break;
  }
  const V3 centre = 0.5 * (start + goal);
  auto lm = test::local_map_from_world(world, V3(centre.x(), centre.y(), 1.25), V3(12.8, 12.8, 3.2));
  PlanningProblem p = ground_problem(*lm, V3(start.x(), start.y(), kGround), goal);
  p.start.yaw = 0.0;
  HybridAStarParams params;
  params.horizon = 20.0;
  HybridAStar planner(params);
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message << " expansions " << r.stats.expansions;
  test::PathReport rep;
  expect_valid_path(r, world, p, params, &rep);
  EXPECT_GE(r.stats.energy.takeoffs, 1);
  EXPECT_EQ(rep.samples.back().mode, Mode::Ground);
  // Over the barrier (x = 0) the robot is airborne above its 1.5 m top.
  for (const PathSample& s : rep.samples) {
    if (std::abs(s.p.x()) < 0.1) {
      EXPECT_GT(s.p.z(), 1.5) << "t = " << s.t;
    }
  }
}

TEST(HybridAStar, CorridorWorldPathIsCollisionFree) {
  const std::uint64_t seed = test::test_seed(3);
  SCOPED_TRACE(testing::Message() << "HENAV_TEST_SEED=" << seed);
  const sim::World world = sim::generate_world(sim::WorldKind::Corridor, seed);
  const V3 start(world.start().x(), world.start().y(), kGround);
  const Aabb region{V3(start.x() - 1.0, -1.6, 0.0), V3(start.x() + 8.0, 1.6, 2.6)};
  auto grid = test::grid_from_world(world, region);
  // Goal: the first body-free floor spot about 7 m down the corridor.
  V3 goal(start.x() + 7.0, 0.0, kGround);
  bool found = false;
  for (double dx = 0.0; dx < 1.0 && !found; dx += 0.1)
    for (double y = -1.0; y <= 1.0 && !found; y += 0.1) {
      RobotBody big;
      big.box_size = V3(0.8, 0.8, 0.2);
      const V3 g(start.x() + 7.0 + dx, y, kGround);
      if (!world.collides(big, Pose::from_xyz_yaw(g, 0.0))) {
        goal = g;
        found = true;
      }
    }
  ASSERT_TRUE(found);
  const PlanningProblem p = ground_problem(*grid, start, goal);
  HybridAStarParams params;
  params.horizon = 15.0;  // the goal may lie just beyond the default 7.5 m
  HybridAStar planner(params);
  const SearchResult r = planner.search(p);
  ASSERT_EQ(r.status, PlanStatus::Success) << r.message << " expansions " << r.stats.expansions;
  expect_valid_path(r, world, p, planner.params());
}

}  // namespace
}  // namespace henav::plan
