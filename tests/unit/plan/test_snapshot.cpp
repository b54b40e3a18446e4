// PlanSnapshot: a frozen plan call answers every query as its source map did, survives a save
// and a load, is refused when damaged, and plans the same trajectory; the Replanner's on_plan
// hook sees every plan call.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "agp_test_util.hpp"
#include "henav/core/error.hpp"
#include "henav/map/local_map.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/plan/replanner.hpp"
#include "henav/plan/snapshot.hpp"

namespace henav::plan {
namespace {

using V3 = Eigen::Vector3d;

// A LocalMap with free, occupied, unknown and predicted cells, and a flying start over it.
struct MapScene {
  map::LocalMap map{map::LocalMapOptions{}, V3(2.0, 0.0, 1.25)};
  PlanningProblem problem;
  MapScene() {
    std::vector<V3> predicted;
    for (double x = -2.95; x < 6.0; x += 0.1)
      for (double y = -2.95; y < 3.0; y += 0.1)
        for (double z = 0.05; z < 2.5; z += 0.1) {
          if (x > 3.0 && x < 3.3 && z < 1.0) predicted.push_back(V3(x, y, z));  // left Unknown, predicted
          else if (x > 1.0 && x < 1.2 && y > 0.5) map.set_cell(V3(x, y, z), map::CellState::Occupied);
          else if (x < 2.0) map.set_cell(V3(x, y, z), map::CellState::Free);
        }
    map.insert_predictions(predicted, 0.0);
    problem.start.p = V3(0.0, -1.0, 1.2);
    problem.start.v = V3(0.5, 0.1, 0.0);
    problem.start.mode = Mode::Aerial;
    problem.goal.p = V3(5.0, 0.0, 0.1);
    problem.goal.mode = Mode::Ground;
    problem.limits.max_vel = 1.8;
    problem.body.box_size = V3(0.4, 0.3, 0.2);
    problem.map = &map;
  }
};

// Every query at random points in and around the bounds gives the source's answer.
void expect_same_answers(const map::OccupancyQuery& a, const map::OccupancyQuery& b) {
  std::mt19937_64 rng(7);
  const Aabb box = a.bounds();
  std::uniform_real_distribution<double> U(-0.2, 1.2);
  int checked = 0;
  for (int i = 0; i < 20000; ++i) {
    const V3 p = box.min + (box.max - box.min).cwiseProduct(V3(U(rng), U(rng), U(rng)));
    const bool inside = (p.array() >= box.min.array()).all() && (p.array() < box.max.array()).all();
    if (!inside && p.z() >= box.min.z() && p.z() < box.max.z()) continue;  // beside the window: Unknown both
    for (const map::Predictions pr : {map::Predictions::Include, map::Predictions::Exclude}) {
      ASSERT_EQ(a.state(p, pr), b.state(p, pr)) << p.transpose();
      ASSERT_EQ(a.is_occupied_inflated(p, pr), b.is_occupied_inflated(p, pr)) << p.transpose();
    }
    ++checked;
  }
  EXPECT_GT(checked, 10000);
}

TEST(PlanSnapshot, AnswersAsTheMapItWasTakenFrom) {
  const MapScene sc;
  const PlanSnapshot snap = PlanSnapshot::capture(sc.problem, 12.5);
  EXPECT_DOUBLE_EQ(snap.time(), 12.5);
  EXPECT_EQ(snap.dims(), sc.map.dims());
  EXPECT_GT(snap.predicted_cells(), 1000u);
  expect_same_answers(sc.map, snap);
  // Rays: through the observed wall, through the predicted band only with predictions.
  EXPECT_TRUE(snap.ray_blocked(V3(0.5, 1.0, 0.5), V3(1.5, 1.0, 0.5), false));
  EXPECT_FALSE(snap.ray_blocked(V3(0.5, -1.0, 0.5), V3(1.5, -1.0, 0.5), true));
  EXPECT_TRUE(snap.ray_blocked(V3(2.5, 0.0, 0.5), V3(3.8, 0.0, 0.5), false, map::Predictions::Include));
  EXPECT_FALSE(snap.ray_blocked(V3(2.5, 0.0, 0.5), V3(3.8, 0.0, 0.5), false, map::Predictions::Exclude));
  const PlanningProblem p = snap.problem();
  EXPECT_EQ(p.map, &snap);
  EXPECT_EQ(p.start.v, sc.problem.start.v);
  PlanningProblem no_map = sc.problem;
  no_map.map = nullptr;
  EXPECT_THROW(PlanSnapshot::capture(no_map, 0.0), Error);
}

TEST(PlanSnapshot, SurvivesASaveAndALoad) {
  const MapScene sc;
  const PlanSnapshot snap = PlanSnapshot::capture(sc.problem, 3.25);
  const std::string path = testing::TempDir() + "/snapshot_roundtrip.plansnap";
  snap.save(path);
  const PlanSnapshot back = PlanSnapshot::load(path);
  EXPECT_DOUBLE_EQ(back.time(), 3.25);
  expect_same_answers(sc.map, back);
  const PlanningProblem a = snap.problem(), b = back.problem();
  EXPECT_EQ(a.start.p, b.start.p);
  EXPECT_EQ(a.start.v, b.start.v);
  EXPECT_EQ(a.start.a, b.start.a);
  EXPECT_EQ(a.start.mode, b.start.mode);
  EXPECT_EQ(a.start.yaw.has_value(), b.start.yaw.has_value());
  EXPECT_EQ(a.goal.p, b.goal.p);
  EXPECT_EQ(a.goal.tolerance, b.goal.tolerance);
  EXPECT_EQ(a.goal.mode, b.goal.mode);
  EXPECT_EQ(a.limits.max_vel, b.limits.max_vel);
  EXPECT_EQ(a.body.box_size, b.body.box_size);
  EXPECT_EQ(b.map, &back);
}

std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
void write_all(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}
ErrorCode load_error(const std::string& path) {
  try {
    PlanSnapshot::load(path);
  } catch (const Error& e) {
    return e.code();
  }
  return ErrorCode::InvalidArgument;  // no error: not what any case expects
}

TEST(PlanSnapshot, DamagedFilesAreRefused) {
  const MapScene sc;
  const std::string good = testing::TempDir() + "/snapshot_good.plansnap";
  PlanSnapshot::capture(sc.problem, 1.0).save(good);
  const std::string bytes = read_all(good);
  const std::string bad = testing::TempDir() + "/snapshot_bad.plansnap";
  EXPECT_EQ(load_error(testing::TempDir() + "/no_such.plansnap"), ErrorCode::IoError);
  std::string b = bytes;
  b[0] = 'X';
  write_all(bad, b);
  EXPECT_EQ(load_error(bad), ErrorCode::ParseError);  // magic
  write_all(bad, bytes.substr(0, bytes.size() - 100));
  EXPECT_EQ(load_error(bad), ErrorCode::ParseError);  // truncated
  b = bytes;
  b[b.size() / 2] = static_cast<char>(b[b.size() / 2] ^ 1);
  write_all(bad, b);
  EXPECT_EQ(load_error(bad), ErrorCode::ParseError);  // checksum
  write_all(bad, bytes + "x");
  EXPECT_EQ(load_error(bad), ErrorCode::ParseError);  // trailing bytes
  EXPECT_NO_THROW(PlanSnapshot::load(good));
}

TEST(PlanSnapshot, PlansTheTrajectoryTheMapGave) {
  const test::AgScene s = test::make_ag_scene(sim::WorldKind::Room, 1, 6.0);
  PlanningProblem p;
  p.start.p = s.start;
  p.start.yaw = 0.0;
  p.goal.p = s.goal;
  p.map = s.grid.get();
  const PlanSnapshot snap = PlanSnapshot::capture(p, 0.0);
  AgPlanner a, b;
  const PlanResult on_map = a.plan(p);
  const PlanResult on_snapshot = b.plan(snap.problem());
  ASSERT_TRUE(has_path(on_map.status)) << on_map.message;
  EXPECT_EQ(on_map.status, on_snapshot.status);
  EXPECT_EQ(on_map.message, on_snapshot.message);
  EXPECT_EQ(on_map.search.expansions, on_snapshot.search.expansions);
  ASSERT_FALSE(on_snapshot.trajectory.empty());
  EXPECT_EQ(on_map.trajectory.spline().control_points(), on_snapshot.trajectory.spline().control_points());
}

TEST(PlanSnapshot, TheReplannerShowsEveryPlanCall) {
  const test::AgScene s = test::make_ag_scene(sim::WorldKind::Room, 1, 6.0);
  int seen = 0;
  ReplannerParams params;
  params.on_plan = [&](const PlanningProblem& pb, double now) {
    ++seen;
    EXPECT_NE(pb.map, nullptr);
    EXPECT_GE(now, 0.0);
  };
  Replanner rp(params);
  Goal g;
  g.p = s.goal;
  ASSERT_TRUE(rp.set_goal(g).is_ok());
  State odom;
  odom.p = s.start;
  odom.yaw = 0.0;
  for (double t = 0.0; t < 3.0; t += 0.02) {
    rp.update(t, odom, *s.grid);
    odom = to_state(rp.setpoint(t + 0.02));
  }
  EXPECT_GE(rp.stats().plan_calls, 2);
  EXPECT_EQ(seen, rp.stats().plan_calls);
}

}  // namespace
}  // namespace henav::plan
