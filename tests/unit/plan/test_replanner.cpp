// Replanner: EGO's FSM driven by explicit updates; closed loop with perfect tracking in a room,
// emergency stop when a wall appears, bad inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include "agp_test_util.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/plan/replanner.hpp"

namespace henav::plan {
namespace {

using V3 = Eigen::Vector3d;

// A closed loop with perfect tracking: updates every 0.02 s until the goal is reached or t_max.
struct Loop {
  double t = 0.0;
  State odom;
  bool collided = false;  // the default body touched the true world at some setpoint
  double max_z = 0.0;
  int replans_seen = 0;
  bool emergency = false;
  std::string message;  // of the first emergency stop
};
// `each` (optional) sees the replanner after every update.
Loop run_loop(Replanner& rp, const sim::World& world, const map::OccupancyQuery& m, const V3& start, const V3& goal,
              double t_max, const std::function<void(const Replanner&)>& each = {}) {
  Goal g;
  g.p = goal;
  EXPECT_TRUE(rp.set_goal(g).is_ok());
  Loop l;
  l.odom.p = start;
  l.odom.yaw = 0.0;
  const RobotBody body;
  for (; l.t < t_max && !rp.goal_reached(); l.t += 0.02) {
    const ReplanStep step = rp.update(l.t, l.odom, m);
    if (step.replanned) ++l.replans_seen;
    if (each) each(rp);
    if (step.state == ReplanState::EmergencyStop && !l.emergency) {
      l.emergency = true;
      l.message = step.message;
    }
    const Setpoint sp = rp.setpoint(l.t + 0.02);
    if (!l.collided && world.collides(body, Pose::from_xyz_yaw(sp.p, sp.yaw))) l.collided = true;
    l.max_z = std::max(l.max_z, sp.p.z());
    l.odom = to_state(sp);
  }
  return l;
}

// A replanner with a small node pool (it fails fast once boxed in), heading for `goal`.
Replanner fail_fast_replanner(ReplannerParams params, const V3& goal) {
  params.planner.front_end.pool_size = 3000;
  Replanner rp(params);
  Goal g;
  g.p = goal;
  EXPECT_TRUE(rp.set_goal(g).is_ok());
  return rp;
}

State resting_at(const V3& p) {
  State s;
  s.p = p;
  s.yaw = 0.0;
  return s;
}

// Updates every 0.02 s from t = 0 with perfect tracking, starting at rest at the origin, until
// t_end; returns the odometry then and sets *t to the first time not updated.
State drive_from_origin(Replanner& rp, const map::OccupancyQuery& m, double t_end, double* t) {
  State odom = resting_at(V3(0, 0, 0.1));
  for (*t = 0.0; *t < t_end; *t += 0.02) {
    rp.update(*t, odom, m);
    odom = to_state(rp.setpoint(*t + 0.02));
  }
  return odom;
}

TEST(Replanner, ParamsAndBadInputs) {
  ReplannerParams p;
  EXPECT_TRUE(p.validate().is_ok());
  EXPECT_DOUBLE_EQ(p.replan_distance, 1.5);
  EXPECT_DOUBLE_EQ(p.no_replan_distance, 2.0);
  EXPECT_DOUBLE_EQ(p.planning_horizon, 7.5);
  EXPECT_DOUBLE_EQ(p.emergency_time, 1.0);
  p.planning_horizon = -1.0;
  EXPECT_NE(p.validate().message().find("planning_horizon"), std::string::npos);
  EXPECT_THROW(Replanner{p}, Error);
  Replanner r;
  EXPECT_EQ(r.state(), ReplanState::Init);
  Goal g;
  g.p = V3(std::nan(""), 0, 0);
  EXPECT_FALSE(r.set_goal(g).is_ok());
  const auto grid = test::grid_from_world(test::box_world({}, Aabb{V3(-1, -3, 0), V3(8, 3, 2.6)}),
                                          Aabb{V3(-1, -3, 0), V3(8, 3, 2.6)});
  State o;
  o.p = V3(0, 0, 0.1);
  EXPECT_EQ(r.update(0.0, o, *grid).state, ReplanState::WaitTarget);  // no goal yet
  o.p.x() = std::nan("");
  EXPECT_EQ(r.update(0.01, o, *grid).last_status, PlanStatus::InvalidInput);
  EXPECT_EQ(to_string(ReplanState::EmergencyStop), "EMERGENCY_STOP");
}

TEST(Replanner, ReachesTheGoalAcrossTheRoomWithPerfectTracking) {
  // 12 m across the barrier: beyond the 7.5 m horizon, so local targets and replans are needed.
  const test::AgScene s = test::make_ag_scene(sim::WorldKind::Room, 1, 6.0);
  const RobotBody robot;
  ASSERT_FALSE(s.world.collides(robot, Pose::from_xyz_yaw(s.goal, 0.0))) << "goal " << s.goal.transpose();
  ASSERT_FALSE(s.world.collides(robot, Pose::from_xyz_yaw(s.start, 0.0))) << "start " << s.start.transpose();
  Replanner rp;
  const Loop l = run_loop(rp, s.world, *s.grid, s.start, s.goal, 60.0);
  EXPECT_FALSE(l.emergency) << l.message;
  EXPECT_TRUE(rp.goal_reached()) << "t = " << l.t << " state " << to_string(rp.state());
  EXPECT_FALSE(l.collided);
  EXPECT_EQ(rp.state(), ReplanState::WaitTarget);
  EXPECT_LE((l.odom.p - V3(s.goal.x(), s.goal.y(), 0.1)).norm(), 0.35);
  EXPECT_EQ(l.odom.mode, Mode::Ground);
  EXPECT_GE(rp.stats().new_trajectories, 1);
  EXPECT_GE(rp.stats().replans, 1);  // distance-triggered replans
  EXPECT_EQ(l.replans_seen, rp.stats().new_trajectories + rp.stats().replans);
  EXPECT_EQ(rp.stats().emergency_stops, 0);
}

TEST(Replanner, EscapesAStartTheInflatedMapCovers) {
  // A thin post 0.1 m beside the body: the true body is clear, but the inflated map covers the
  // body at the start, so every planner answers StartInCollision there.
  const Aabb region{V3(-1.0, -2.0, 0.0), V3(5.0, 2.0, 2.6)};
  const sim::World world = test::box_world({{V3(0.0, 0.30, 0.0), V3(0.1, 0.40, 1.0)}}, region);
  const auto grid = test::grid_from_world(world, region);
  const V3 start(0.0, 0.0, 0.1), goal(4.0, 0.0, 0.1);
  const RobotBody body;
  ASSERT_FALSE(world.collides(body, Pose::from_xyz_yaw(start, 0.0)));
  {
    PlanningProblem p;
    p.start.p = start;
    p.start.yaw = 0.0;
    p.goal.p = goal;
    p.map = grid.get();
    AgPlanner direct;
    ASSERT_EQ(direct.plan(p).status, PlanStatus::StartInCollision);  // the premise
  }
  Replanner rp;
  const Loop l = run_loop(rp, world, *grid, start, goal, 20.0);
  EXPECT_TRUE(rp.goal_reached()) << "t = " << l.t << " state " << to_string(rp.state());
  EXPECT_FALSE(l.collided);
  EXPECT_GE(rp.stats().escapes, 1);
  EXPECT_EQ(rp.stats().emergency_stops, 0);
}

// A long full-width block (1 m high, 8.6 m deep) starts just ahead: the guide point at the
// horizon is inside it. The local target is taken past the block, so the robot flies over; a
// target pulled back toward the robot stayed inside the inflated block up to the robot itself,
// and the robot never moved (GoalInCollision at every update).
TEST(Replanner, TargetsPastAnObstacleThatCoversTheGuideAtTheHorizon) {
  const Aabb region{V3(-1.0, -3.0, 0.0), V3(13.0, 3.0, 2.6)};
  const sim::World world = test::box_world({{V3(0.6, -4.0, 0.0), V3(9.2, 4.0, 1.0)}}, region);
  const auto grid = test::grid_from_world(world, region);
  const V3 start(0.0, 0.0, 0.1), goal(12.0, 0.0, 0.1);
  Replanner rp;
  const Loop l = run_loop(rp, world, *grid, start, goal, 30.0);
  EXPECT_TRUE(rp.goal_reached()) << "t = " << l.t << " state " << to_string(rp.state()) << " at "
                                 << l.odom.p.transpose();
  EXPECT_FALSE(l.collided);
  EXPECT_GT(l.max_z, 1.0 + RobotBody{}.half_height());  // over the block
  EXPECT_LT(l.t, 20.0);
}

TEST(Replanner, StopsWhenAWallAppearsAheadAndNoPlanExists) {
  const Aabb region{V3(-1, -3, 0), V3(10, 3, 2.6)};
  const auto empty = test::grid_from_world(test::box_world({}, region), region);
  Replanner rp = fail_fast_replanner({}, V3(8, 0, 0.1));
  double t = 0.0;
  State odom = drive_from_origin(rp, *empty, 1.0, &t);
  ASSERT_EQ(rp.state(), ReplanState::ExecTraj);
  ASSERT_GT(odom.v.norm(), 0.3);
  // A floor-to-ceiling wall across the whole map 0.8 m ahead, and one behind: boxed in.
  const double x = odom.p.x();
  const sim::World boxed = test::box_world({{V3(x + 0.8, -3.5, 0.0), V3(x + 1.0, 3.5, 2.6)},
                                             {V3(x - 1.0, -3.5, 0.0), V3(x - 0.8, 3.5, 2.6)}}, region);
  const auto grid = test::grid_from_world(boxed, region);
  const ReplanStep step = rp.update(t, odom, *grid);
  EXPECT_EQ(step.state, ReplanState::EmergencyStop) << step.message;
  EXPECT_GE(rp.stats().safety_triggers, 1);
  EXPECT_EQ(rp.stats().emergency_stops, 1);
  EXPECT_LE((rp.setpoint(t + 1.0).p - odom.p).norm(), 1e-9);  // holds the position
  EXPECT_EQ(rp.setpoint(t + 1.0).v.norm(), 0.0);
  State still = odom;
  still.v.setZero();
  EXPECT_NE(rp.update(t + 0.5, still, *grid).state, ReplanState::EmergencyStop);  // at rest -> GEN_NEW_TRAJ
}

// Boxed in between two floor-to-ceiling walls, every GenNewTraj fails: the retries back off
// (0.1, 0.2, 0.4, 0.8, then every 1 s) instead of running the three stages in every update, and
// once the way opens the next retry, at most max_retry_interval later, finds a plan.
TEST(Replanner, BacksOffWhileNoPlanExists) {
  const Aabb region{V3(-1, -3, 0), V3(10, 3, 2.6)};
  const auto boxed = test::grid_from_world(
      test::box_world({{V3(1.0, -3.5, 0.0), V3(1.2, 3.5, 2.6)}, {V3(-0.6, -3.5, 0.0), V3(-0.4, 3.5, 2.6)}}, region),
      region);
  const auto open = test::grid_from_world(test::box_world({}, region), region);
  for (const double interval : {0.0, 0.1}) {
    ReplannerParams params;
    params.retry_interval = interval;
    Replanner rp = fail_fast_replanner(params, V3(8, 0, 0.1));
    const State odom = resting_at(V3(0, 0, 0.1));
    int updates = 0;
    const double t_boxed = interval == 0.0 ? 0.2 : 3.0;  // (every update fails slowly)
    for (int k = 0; k * 0.01 < t_boxed - 1e-9; ++k, ++updates) rp.update(k * 0.01, odom, *boxed);
    EXPECT_EQ(rp.stats().new_trajectories, 0);
    if (interval == 0.0) {
      EXPECT_EQ(rp.stats().failures, updates);  // EGO: every update
      EXPECT_EQ(rp.stats().deferred, 0);
      continue;
    }
    EXPECT_EQ(rp.stats().failures, 6);  // t = 0, 0.1, 0.3, 0.7, 1.5, 2.5
    EXPECT_EQ(rp.stats().deferred, updates - 6);
    EXPECT_LE(rp.stats().plan_calls, 18);
    double t = 3.0;
    for (int k = 300; k <= 410 && rp.stats().new_trajectories == 0; ++k) {
      t = k * 0.01;
      rp.update(t, odom, *open);
    }
    EXPECT_EQ(rp.stats().new_trajectories, 1) << "no plan by t = " << t;
    EXPECT_EQ(rp.stats().failures, 6);
    EXPECT_EQ(rp.state(), ReplanState::ExecTraj);
    EXPECT_GE(t, 3.5 - 1e-9);  // the retry after 2.5 + 1.0 (or the next update, by rounding)
    EXPECT_LE(t, 3.51 + 1e-9);
  }
  ReplannerParams bad;
  bad.max_retry_interval = 0.05;  // below retry_interval
  EXPECT_NE(bad.validate().message().find("retry_interval"), std::string::npos);
}

// ReplanStep::attempts: one record per plan() call, in order, the adopted one last and only when
// the update replanned; a failed update lists its fallback stages.
void check_attempts(const ReplanStep& step, int calls, double now, const Replanner& rp) {
  ASSERT_EQ(static_cast<int>(step.attempts.size()), calls);
  EXPECT_EQ(step.planned, calls > 0);
  for (std::size_t i = 0; i < step.attempts.size(); ++i) {
    const PlanAttempt& a = step.attempts[i];
    EXPECT_GE(a.stage, 0);
    EXPECT_LE(a.stage, 2);
    if (i > 0) {
      EXPECT_GT(a.stage, step.attempts[i - 1].stage);  // one try per stage, in order
    }
    EXPECT_TRUE(a.target.p.allFinite());
    EXPECT_EQ(a.adopted, step.replanned && i + 1 == step.attempts.size());
    if (!a.adopted) continue;
    const Trajectory& tr = rp.trajectory();
    EXPECT_NEAR(a.duration, tr.end_time() - now, 1e-9);
    EXPECT_TRUE(a.end.isApprox(tr.sample(tr.end_time()).p));
    EXPECT_TRUE(a.extent.contains(a.end));
    EXPECT_TRUE(a.extent.contains(tr.sample(now).p));
    EXPECT_TRUE(a.extent.contains(tr.sample(0.5 * (now + tr.end_time())).p));
    EXPECT_GE(a.fly_time, 0.0);
    EXPECT_LE(a.fly_time, a.duration + 1e-9);
  }
}

TEST(Replanner, RecordsEveryPlanCallOfAnUpdate) {
  const test::AgScene s = test::make_ag_scene(sim::WorldKind::Room, 1, 6.0);
  Replanner rp;
  Goal g;
  g.p = s.goal;
  ASSERT_TRUE(rp.set_goal(g).is_ok());
  State odom = resting_at(s.start);
  int adopted = 0, flown = 0;
  for (double t = 0.0; t < 60.0 && !rp.goal_reached(); t += 0.02) {
    const int before = rp.stats().plan_calls, escapes_before = rp.stats().escapes;
    const ReplanStep step = rp.update(t, odom, *s.grid);
    // An escape plans its stage twice and lists the second call.
    check_attempts(step, rp.stats().plan_calls - before - (rp.stats().escapes - escapes_before), t, rp);
    for (const PlanAttempt& a : step.attempts) {
      adopted += a.adopted ? 1 : 0;
      flown += a.adopted && a.fly_time > 0.0 ? 1 : 0;
    }
    odom = to_state(rp.setpoint(t + 0.02));
  }
  EXPECT_TRUE(rp.goal_reached());
  EXPECT_EQ(adopted, rp.stats().new_trajectories + rp.stats().replans);
  EXPECT_GE(flown, 1);  // the room's barrier is flown over

  // Boxed in: every stage fails, nothing is adopted.
  const Aabb region{V3(-1, -3, 0), V3(10, 3, 2.6)};
  const auto boxed = test::grid_from_world(
      test::box_world({{V3(1.0, -3.5, 0.0), V3(1.2, 3.5, 2.6)}, {V3(-0.6, -3.5, 0.0), V3(-0.4, 3.5, 2.6)}}, region),
      region);
  Replanner stuck = fail_fast_replanner(ReplannerParams{}, V3(8, 0, 0.1));
  const ReplanStep step = stuck.update(0.0, resting_at(V3(0, 0, 0.1)), *boxed);
  EXPECT_FALSE(step.replanned);
  check_attempts(step, stuck.stats().plan_calls, 0.0, stuck);
  EXPECT_GE(step.attempts.size(), 2u);
  for (const PlanAttempt& a : step.attempts) {
    EXPECT_FALSE(has_path(a.status) && a.duration > 0.0 && a.adopted);
    EXPECT_FALSE(a.message.empty());
  }
}

// Driving, then boxed in by walls far enough ahead that the hit is more than emergency_time
// away: every replan fails. While the current trajectory is still safe the retries back off
// (EGO retried in every update); the robot still stops before the wall.
TEST(Replanner, BacksOffReplansWhileTheTrajectoryRunsOn) {
  const Aabb region{V3(-1, -3, 0), V3(12, 3, 2.6)};
  const auto empty = test::grid_from_world(test::box_world({}, region), region);
  for (const double interval : {0.0, 0.1}) {
    ReplannerParams params;
    params.retry_interval = interval;
    Replanner rp = fail_fast_replanner(params, V3(11, 0, 0.1));
    double t = 0.0;
    State odom = drive_from_origin(rp, *empty, 1.0, &t);
    ASSERT_EQ(rp.state(), ReplanState::ExecTraj);
    const double x = odom.p.x();
    const sim::World boxed = test::box_world({{V3(x + 3.0, -3.5, 0.0), V3(x + 3.2, 3.5, 2.6)},
                                               {V3(x - 1.0, -3.5, 0.0), V3(x - 0.8, 3.5, 2.6)}}, region);
    const auto grid = test::grid_from_world(boxed, region);
    const int failures_before = rp.stats().failures;
    const RobotBody body;
    bool collided = false;
    double t_stop = -1.0;
    int updates = 0, failed_by_stop = 0;
    for (; t < 6.0 && (t_stop < 0.0 || interval > 0.0); t += 0.02, ++updates) {
      const ReplanStep step = rp.update(t, odom, *grid);
      if (step.state == ReplanState::EmergencyStop && t_stop < 0.0) {
        t_stop = t;
        failed_by_stop = rp.stats().failures - failures_before;
      }
      const Setpoint sp = rp.setpoint(t + 0.02);
      collided = collided || boxed.collides(body, Pose::from_xyz_yaw(sp.p, sp.yaw));
      odom = to_state(sp);
    }
    EXPECT_FALSE(collided);
    EXPECT_GE(t_stop, 0.0) << "no emergency stop";
    EXPECT_LT(odom.p.x(), x + 3.0 - body.footprint_radius());
    const int failed = rp.stats().failures - failures_before;
    EXPECT_GT(t_stop, 1.3);  // the hit comes within emergency_time about 0.5 s after the walls appear
    if (interval == 0.0) {
      EXPECT_GT(failed_by_stop, 20) << "EGO: every update (a ReplanTraj and a safety replan) until the stop";
      EXPECT_EQ(rp.stats().deferred, 0);
    } else {
      EXPECT_LE(failed_by_stop, 4);  // at 1.0, 1.1, 1.3 (+ rounding)
      // Over the 5 s: 0, 0.1, 0.3, 0.7, 1.5, 2.5, 3.5, 4.5 after the walls appear (+ rounding).
      EXPECT_LE(failed, 10);
      EXPECT_GE(failed, 4);
      EXPECT_GT(rp.stats().deferred, updates / 2);
    }
  }
}

// A 1 m wall across y -1 .. 3: without a fence the robot drives round its end at y < -1 (cheap);
// with the fence at y >= -1.2 that way is outside, so it flies over, and no trajectory it adopts
// leaves the fence.
TEST(Replanner, StaysInsideTheGeofence) {
  const Aabb region{V3(-1.0, -3.0, 0.0), V3(9.0, 3.0, 2.6)};
  const sim::World world = test::box_world({{V3(3.0, -1.0, 0.0), V3(3.3, 3.0, 1.0)}}, region);
  const auto grid = test::grid_from_world(world, region);
  ReplannerParams fenced;
  fenced.geofence = Geofence{Eigen::Vector2d(-1.0, -1.2), Eigen::Vector2d(9.0, 3.0)};
  ASSERT_TRUE(fenced.validate().is_ok());
  for (const bool with_fence : {false, true}) {
    Replanner rp(with_fence ? fenced : ReplannerParams{});
    double min_y = 0.0;  // over every adopted trajectory, less the body's footprint radius
    const auto track = [&](const Replanner& r) {
      if (!r.has_trajectory()) return;
      const Trajectory& tr = r.trajectory();
      for (double s = tr.start_time(); s <= tr.end_time(); s += 0.05)
        min_y = std::min(min_y, tr.sample(s).p.y() - RobotBody{}.footprint_radius());
    };
    const Loop l = run_loop(rp, world, *grid, V3(0.0, 0.0, 0.1), V3(7.0, 0.0, 0.1), 30.0, track);
    EXPECT_TRUE(rp.goal_reached()) << "fence " << with_fence << " at " << l.odom.p.transpose();
    EXPECT_FALSE(l.collided);
    if (with_fence) {
      EXPECT_GE(min_y, -1.2 - 0.1);
      EXPECT_GT(l.max_z, 1.0) << "flies over the wall";
    } else {
      EXPECT_LT(min_y, -1.2 - 0.1) << "drives round the wall's end";
      EXPECT_LT(l.max_z, 0.5);
    }
  }
  ReplannerParams bad;
  bad.geofence = Geofence{Eigen::Vector2d(1.0, 0.0), Eigen::Vector2d(0.0, 1.0)};
  EXPECT_NE(bad.validate().message().find("geofence"), std::string::npos);
}

}  // namespace
}  // namespace henav::plan
