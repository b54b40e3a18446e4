// run_trial: closed-loop trials in simulated time (room with truth and with camera sensing),
// determinism, timeout, a real collision (an obstacle the map cannot see), bad specs.
#include <gtest/gtest.h>

#include <cmath>

#include "henav/core/error.hpp"
#include "henav/pipeline.hpp"
#include "henav/plan/snapshot.hpp"
#include "henav/sim/trial.hpp"
#include "henav/sim/world_gen.hpp"

namespace henav::sim {
namespace {

using V3 = Eigen::Vector3d;

// Start (0, 0) and goal (8, 0) on the floor; `obstacles` between them.
World custom_world(std::vector<Primitive> obstacles) {
  WorldSpec w;
  w.kind = WorldKind::Custom;
  w.bounds = Aabb{V3(-2, -4, 0), V3(10, 4, 5)};
  w.obstacles = std::move(obstacles);
  w.start = V3(0, 0, 0.1);
  w.goal = V3(8, 0, 0.1);
  return World(w);
}

void expect_consistent(const TrialResult& r, const TrialSpec& spec) {
  EXPECT_NEAR(r.drive_time_s + r.fly_time_s, r.move_time_s, 1e-6);
  const double mode_energy = r.drive_time_s * spec.energy.drive_power_w + r.fly_time_s * spec.energy.fly_power_w;
  EXPECT_GE(r.energy_j, mode_energy - 1e-6);
  EXPECT_LE(r.energy_j, mode_energy + r.mode_switches * spec.energy.takeoff_energy_j + 1e-6);
  EXPECT_GE(r.path_length_m, 0.0);
  EXPECT_GE(r.plan_ms_p95, r.plan_ms_median);
  EXPECT_EQ(r.ssc_ms_median, 0.0);  // no network in these trials
  EXPECT_EQ(r.esdf_ms_median, 0.0);
  if (spec.record_path) {
    ASSERT_FALSE(r.path.empty());
    EXPECT_NEAR(r.path.back().t, r.move_time_s, 1e-9);
  }
}

TEST(Trial, MethodNames) {
  for (Method m : {Method::Henav, Method::Ag, Method::Ego, Method::Esdf, Method::Astar}) {
    ASSERT_TRUE(parse_method(to_string(m)).has_value());
    EXPECT_EQ(*parse_method(to_string(m)), m);
  }
  EXPECT_EQ(to_string(Method::Esdf), "esdf");
  EXPECT_FALSE(parse_method("EGO").has_value());
  EXPECT_FALSE(parse_method("").has_value());
}

// Room seed 1 with truth sensing at 10 Hz (the truth scan is dense: 10 Hz keeps tests short).
TrialSpec room1_truth(Method method) {
  TrialSpec spec;
  spec.world = WorldKind::Room;
  spec.seed = 1;
  spec.method = method;
  spec.sensing = Sensing::Truth;
  spec.camera_rate_hz = 10.0;
  return spec;
}

TEST(Trial, RoomWithTruthSensingReachesTheGoal) {
  TrialSpec spec = room1_truth(Method::Ag);
  const TrialResult r = run_trial(spec);
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_FALSE(r.collided) << r.message;
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.world, "room");
  EXPECT_EQ(r.method, "ag");
  EXPECT_EQ(r.sensing, "truth");
  EXPECT_EQ(r.seed, 1u);
  // The barrier at x = 0 is 1.5 m tall and spans the room: the robot must fly over it.
  EXPECT_GT(r.fly_time_s, 0.0);
  EXPECT_GE(r.mode_switches, 1);  // a take-off (the trial may end within the tolerance before landing)
  EXPECT_GE(r.replans, 2);        // the goal is 16 m away, beyond the 7.5 m horizon
  EXPECT_GT(r.plan_ms_median, 0.0);
  EXPECT_GT(r.map_ms_median, 0.0);
  EXPECT_GT(r.path_length_m, 15.0);
  EXPECT_LE((r.path.back().p - generate_world(WorldKind::Room, 1).goal()).norm(), spec.goal_tolerance);
  EXPECT_EQ(r.message.find("no network"), std::string::npos);
  expect_consistent(r, spec);
}

TEST(Trial, HenavRunsTheShippedModelByDefault) {
  // No weights_path: the henav method loads models/lbscnet-robot-local.hnw (2 s of a trial).
  TrialSpec spec;
  spec.world = WorldKind::Room;
  spec.seed = 2;
  spec.method = Method::Henav;
  spec.sensing = Sensing::Camera;
  spec.timeout_s = 2.0;
  const TrialResult r = run_trial(spec);
  EXPECT_FALSE(r.collided) << r.message;
  EXPECT_GT(r.ssc_ms_median, 0.0) << r.message;  // the network ran
  EXPECT_EQ(r.message.find("no network weights"), std::string::npos) << r.message;
}

TEST(Trial, RoomWithCameraSensingReachesTheGoal) {
  TrialSpec spec;
  spec.world = WorldKind::Room;
  spec.seed = 2;
  spec.method = Method::Henav;
  spec.weights_path = kNoWeights;  // identical to ag, and says so
  spec.sensing = Sensing::Camera;
  const TrialResult r = run_trial(spec);
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_FALSE(r.collided) << r.message;
  EXPECT_EQ(r.method, "henav");
  EXPECT_EQ(r.sensing, "camera");
  EXPECT_NE(r.message.find("no network weights: ran without predictions"), std::string::npos) << r.message;
  EXPECT_GT(r.fly_time_s, 0.0);
  EXPECT_GT(r.drive_time_s, 0.0);
  expect_consistent(r, spec);
}

TEST(Trial, SameSpecGivesTheSameResult) {
  TrialSpec spec;
  spec.world = WorldKind::Custom;
  // A low wall across the way (fly over or go round) and a pillar.
  spec.custom_world = custom_world({Primitive::box(SemanticClass::Wall, V3(4, 0, 0.4), V3(0.15, 2.0, 0.4)),
                                    Primitive::box(SemanticClass::Pillar, V3(2, 0.8, 1.0), V3(0.4, 0.4, 1.0))});
  spec.seed = 7;
  spec.method = Method::Ag;
  spec.tracking_noise_m = 0.01;  // seeded: part of what must repeat
  spec.timeout_s = 4.0;          // the first 4 s (take-off over the wall included) are enough
  const TrialResult a = run_trial(spec);
  const TrialResult b = run_trial(spec);
  EXPECT_GT(a.path_length_m, 3.0) << a.message;
  EXPECT_EQ(a.world, "custom");
  // Everything but the wall-clock timings is identical.
  EXPECT_EQ(a.success, b.success);
  EXPECT_EQ(a.collided, b.collided);
  EXPECT_EQ(a.timed_out, b.timed_out);
  EXPECT_EQ(a.move_time_s, b.move_time_s);
  EXPECT_EQ(a.fly_time_s, b.fly_time_s);
  EXPECT_EQ(a.drive_time_s, b.drive_time_s);
  EXPECT_EQ(a.energy_j, b.energy_j);
  EXPECT_EQ(a.mode_switches, b.mode_switches);
  EXPECT_EQ(a.replans, b.replans);
  EXPECT_EQ(a.path_length_m, b.path_length_m);
  EXPECT_EQ(a.message, b.message);
  ASSERT_EQ(a.path.size(), b.path.size());
  for (std::size_t i = 0; i < a.path.size(); ++i) {
    ASSERT_EQ(a.path[i].p, b.path[i].p) << i;
    ASSERT_EQ(a.path[i].mode, b.path[i].mode) << i;
  }
  // Another noise seed gives another motion.
  spec.seed = 8;
  spec.timeout_s = 1.0;
  const TrialResult c = run_trial(spec);
  ASSERT_LE(c.path.size(), a.path.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < c.path.size(); ++i) differ += (c.path[i].p != a.path[i].p) ? 1 : 0;
  EXPECT_GT(differ, c.path.size() / 2);
}

// A 1 m wall whose only way round lies outside the world's bounds (y < -1.2): without the fence
// the robot drives out of the world and round it; with TrialSpec::geofence it flies over.
TEST(Trial, TheGeofenceKeepsTheRobotInsideTheWorld) {
  WorldSpec w;
  w.kind = WorldKind::Custom;
  w.bounds = Aabb{V3(-2, -1.2, 0), V3(10, 4, 5)};
  w.obstacles = {Primitive::box(SemanticClass::Wall, V3(4, 1.4, 0.5), V3(0.15, 2.4, 0.5))};
  w.start = V3(0, 0, 0.1);
  w.goal = V3(8, 0, 0.1);
  TrialSpec spec;
  spec.world = WorldKind::Custom;
  spec.custom_world = World(w);
  spec.method = Method::Ag;
  spec.sensing = Sensing::Truth;
  // 60 s: fenced, the robot now flies along the wall for ~25 s before it climbs over (the
  // heading-admitted plans and their any-yaw retries alternate; docs/plan-frontend.md, "Narrow
  // gaps"), and reaches the goal at 30.1 s, just past the old 30 s limit. Without the retry it
  // arrived at 18.7 s, as before.
  spec.timeout_s = 60.0;
  for (const bool fence : {false, true}) {
    spec.geofence = fence;
    const TrialResult r = run_trial(spec);
    ASSERT_TRUE(r.success) << "fence " << fence << ": " << r.message;
    double min_y = 0.0, max_z = 0.0;
    for (const TrialSample& s : r.path) {
      min_y = std::min(min_y, s.p.y());
      max_z = std::max(max_z, s.p.z());
    }
    if (fence) {
      EXPECT_GE(min_y, -1.2) << "left the world";
      EXPECT_GT(max_z, 1.0) << "flew over the wall";
    } else {
      EXPECT_LT(min_y, -1.2) << "went round outside the world";
    }
  }
}

TEST(Trial, TimeoutEndsTheTrial) {
  TrialSpec spec;
  spec.world = WorldKind::Custom;
  spec.custom_world = custom_world({});
  spec.timeout_s = 1.0;  // 8 m cannot be driven in 1 s at 2 m/s
  spec.method = Method::Ag;
  spec.sensing = Sensing::Truth;
  const TrialResult r = run_trial(spec);
  EXPECT_TRUE(r.timed_out) << r.message;
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.collided);
  EXPECT_NEAR(r.move_time_s, 1.0, 1e-9);
  EXPECT_NE(r.message.find("timeout"), std::string::npos) << r.message;
  EXPECT_GT(r.path_length_m, 0.3);  // it was on its way
  expect_consistent(r, spec);
}

// --snapshot-at: the plan calls of the update at t = 0 are frozen to files that load again, with
// the trial's start; a directory that cannot be written ends the trial with Error(IoError).
TEST(Trial, SnapshotsFreezeThePlanCallsOfTheUpdatesAsked) {
  TrialSpec spec;
  spec.world = WorldKind::Custom;
  spec.custom_world = custom_world({});
  spec.timeout_s = 0.5;
  spec.method = Method::Ag;
  spec.sensing = Sensing::Truth;
  spec.snapshot_times = {0.0};
  spec.snapshot_dir = testing::TempDir();
  const TrialResult r = run_trial(spec);
  ASSERT_GE(r.snapshots.size(), 1u);
  EXPECT_NE(r.snapshots.front().find("custom-1-ag-truth-t0.00-0.plansnap"), std::string::npos) << r.snapshots.front();
  const plan::PlanSnapshot snap = plan::PlanSnapshot::load(r.snapshots.front());
  EXPECT_DOUBLE_EQ(snap.time(), 0.0);
  EXPECT_LT((snap.problem().start.p - V3(0, 0, 0.1)).norm(), 1e-9);
  spec.snapshot_dir = testing::TempDir() + "/no/such/dir";
  EXPECT_THROW(run_trial(spec), Error);
  spec.snapshot_times = {-1.0};
  EXPECT_THROW(run_trial(spec), Error);
}

TEST(Trial, CollisionWithAnObstacleTheMapCannotSeeIsDetected) {
  // A 4 cm curb across the whole way. The map takes returns within floor_return_height (5 cm)
  // of the floor for the floor itself, so the planner never sees it; the body (0.2 m tall,
  // resting on the floor) runs into it, and the FCL check of the true world must say so.
  TrialSpec spec;
  spec.world = WorldKind::Custom;
  spec.custom_world = custom_world({Primitive::box(SemanticClass::Wall, V3(4, 0, 0.02), V3(0.1, 3.9, 0.02))});
  spec.method = Method::Ag;
  spec.sensing = Sensing::Camera;
  spec.timeout_s = 20.0;
  const TrialResult r = run_trial(spec);
  EXPECT_TRUE(r.collided) << r.message;
  EXPECT_FALSE(r.success);
  ASSERT_TRUE(r.collision_point.has_value());
  // The body's front (0.2 m ahead of its centre) meets the curb's near face at x = 3.9.
  EXPECT_NEAR(r.collision_point->x(), 3.7, 0.1) << r.message;
  EXPECT_NE(r.message.find("collided"), std::string::npos) << r.message;
  EXPECT_NEAR(r.path.back().p.x(), r.collision_point->x(), 1e-12);
  expect_consistent(r, spec);
}

TEST(Trial, BaselinesRunInTheSameHarness) {
  // The first 3 s of each baseline on the short custom course (truth sensing): the record is
  // filled in the same way; esdf reports its ESDF rebuilds apart.
  for (Method m : {Method::Ego, Method::Esdf, Method::Astar}) {
    TrialSpec spec;
    spec.world = WorldKind::Custom;
    spec.custom_world = custom_world({Primitive::box(SemanticClass::Pillar, V3(3, 0, 1.0), V3(0.4, 0.4, 1.0))});
    spec.method = m;
    spec.sensing = Sensing::Truth;
    spec.timeout_s = 3.0;
    const TrialResult r = run_trial(spec);
    EXPECT_EQ(r.method, to_string(m));
    EXPECT_FALSE(r.collided) << r.method << ": " << r.message;
    EXPECT_GE(r.replans, 1) << r.method;
    EXPECT_GT(r.plan_ms_median, 0.0) << r.method;
    EXPECT_GT(r.path_length_m, 1.0) << r.method << ": " << r.message;
    EXPECT_NEAR(r.drive_time_s + r.fly_time_s, r.move_time_s, 1e-6);
    if (m == Method::Esdf) {
      EXPECT_GT(r.esdf_ms_median, 0.0);
    } else {
      EXPECT_EQ(r.esdf_ms_median, 0.0);
    }
    if (m == Method::Ego) {
      EXPECT_GT(r.fly_time_s, 0.0);  // EGO flies everywhere
    }
  }
}

TEST(Trial, AstarReachesTheGoalInRoomSeed1WithTruthSensing) {
  // Regression: every astar replan used to fail ("no usable time-parameterisation of the A*
  // path: collides at ..."): the configuration space's footprint box was smaller than the grown
  // body at 45 degrees, the shortcut path touched it, and the spline through the path cut its
  // corners (or, re-fitted with denser knots, broke the acceleration limit).
  TrialSpec spec = room1_truth(Method::Astar);
  spec.timeout_s = 120.0;      // astar slows down at every corner of its path
  spec.record_path = true;
  const TrialResult r = run_trial(spec);
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_FALSE(r.collided) << r.message;
  EXPECT_FALSE(r.timed_out) << r.message;
  EXPECT_EQ(r.method, "astar");
  EXPECT_GT(r.fly_time_s, 0.0);  // over the barrier
  EXPECT_LE((r.path.back().p - generate_world(WorldKind::Room, 1).goal()).norm(), spec.goal_tolerance);
  // Every executed pose is free of the true world (the harness stops at the first that is not;
  // checked here again on the recorded path).
  const World w = generate_world(WorldKind::Room, 1);
  for (std::size_t i = 0; i < r.path.size(); i += 5)
    ASSERT_FALSE(w.collides(spec.body, Pose::from_xyz_yaw(r.path[i].p, r.path[i].yaw))) << "t = " << r.path[i].t;
  expect_consistent(r, spec);
}

TEST(Trial, BadSpecsThrow) {
  auto throws = [](TrialSpec s, const char* what) {
    try {
      run_trial(s);
      ADD_FAILURE() << "no throw for " << what;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
      EXPECT_NE(e.message().find(what), std::string::npos) << e.message();
    }
  };
  TrialSpec s;
  s.timeout_s = 0.0;
  throws(s, "timeout_s");
  s = TrialSpec{};
  s.goal_tolerance = std::nan("");
  throws(s, "goal_tolerance");
  s = TrialSpec{};
  s.camera_rate_hz = 200.0;
  throws(s, "camera_rate_hz");
  s = TrialSpec{};
  s.tracking_noise_m = -0.1;
  throws(s, "tracking_noise_m");
  s = TrialSpec{};
  s.world = WorldKind::Custom;
  throws(s, "custom_world");
  s = TrialSpec{};
  s.max_failures_without_trajectory = 0;
  throws(s, "max_failures_without_trajectory");
  s = TrialSpec{};
  s.method = static_cast<Method>(42);
  throws(s, "method");
  s = TrialSpec{};
  s.body.box_size.z() = -1.0;
  throws(s, "body");
  EXPECT_TRUE(TrialSpec{}.validate().is_ok());
}

}  // namespace
}  // namespace henav::sim
