// Trajectory: sampling, the span mode rule and hysteresis, yaw rules, energy through
// energy_breakdown, whole-duration collision checks.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/plan/trajectory.hpp"
#include "plan_test_util.hpp"

namespace henav::plan {
namespace {

using V3 = Eigen::Vector3d;
constexpr double kPi = 3.14159265358979323846;

// Control points along a polyline given per point.
UniformBspline spline_of(const std::vector<V3>& pts, double dt = 0.25) {
  Eigen::MatrixXd q(3, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) q.col(static_cast<Eigen::Index>(i)) = pts[i];
  return UniformBspline(q, dt);
}

std::vector<V3> line(const V3& a, const V3& b, int n) {
  std::vector<V3> v;
  for (int i = 0; i < n; ++i) v.push_back(a + (b - a) * (static_cast<double>(i) / (n - 1)));
  return v;
}

TEST(Trajectory, SamplesTheSplineAndHoldsTheEnd) {
  const UniformBspline s = spline_of(line(V3(0, 0, 0.1), V3(3, 0, 0.1), 10));
  const Trajectory tr(s, {}, 5.0);
  EXPECT_DOUBLE_EQ(tr.start_time(), 5.0);
  EXPECT_DOUBLE_EQ(tr.duration(), s.duration());
  EXPECT_LE((tr.sample(6.0).p - s.evaluate(1.0)).norm(), 1e-12);
  const Setpoint after = tr.sample(100.0);
  EXPECT_LE((after.p - s.evaluate(s.duration())).norm(), 1e-12);
  EXPECT_EQ(after.v.norm(), 0.0);
  EXPECT_EQ(after.a.norm(), 0.0);
  EXPECT_LE((tr.sample(0.0).p - s.evaluate(0.0)).norm(), 1e-12);  // clamped before the start
  EXPECT_THROW(Trajectory(s, std::vector<Mode>(3, Mode::Ground), 0.0), Error);
  EXPECT_TRUE(Trajectory().empty());
}

TEST(Trajectory, SpanIsGroundOnlyWhenAllItsControlPointsAreGround) {
  std::vector<V3> pts = line(V3(0, 0, 0.1), V3(4, 0, 0.1), 12);
  std::vector<Mode> modes(12, Mode::Ground);
  for (int i = 5; i <= 6; ++i) {
    pts[static_cast<std::size_t>(i)].z() = 1.0;
    modes[static_cast<std::size_t>(i)] = Mode::Aerial;
  }
  const Trajectory tr(spline_of(pts), modes, 0.0);
  EXPECT_EQ(tr.mode_switches(), 2);
  // Spans 0..8; spans 2..6 touch points 5 or 6.
  for (int span = 0; span < 9; ++span) {
    const double t = (span + 0.5) * 0.25;
    const Mode expect = (span >= 2 && span <= 6) ? Mode::Aerial : Mode::Ground;
    EXPECT_EQ(tr.mode_at(t), expect) << span;
    const Setpoint sp = tr.sample(t);
    if (sp.mode == Mode::Ground) {
      EXPECT_NEAR(sp.p.z(), 0.1, 1e-12);
      EXPECT_NEAR(sp.v.z(), 0.0, 1e-12);
    }
  }
}

TEST(Trajectory, ClassifiesControlPointsWithHysteresis) {
  // z: 0.1, 0.25 (aerial), 0.19 (still aerial: above 0.1 + 0.1 - 0.02), 0.17 (ground), 0.21 (aerial)
  const std::vector<V3> pts = {V3(0, 0, 0.1), V3(0.1, 0, 0.25), V3(0.2, 0, 0.19), V3(0.3, 0, 0.17), V3(0.4, 0, 0.21)};
  const Trajectory tr(spline_of(pts), {}, 0.0, GroundJudge{});
  const std::vector<Mode> want = {Mode::Ground, Mode::Aerial, Mode::Aerial, Mode::Ground, Mode::Aerial};
  EXPECT_EQ(tr.modes(), want);
}

TEST(Trajectory, GroundYawFollowsTheVelocityAndHoldsWhenSlow) {
  // Drive +x, then turn to +y (a quarter arc of control points), stop.
  std::vector<V3> pts;
  for (int i = 0; i < 4; ++i) pts.push_back(V3(0, 0, 0.1));
  for (int i = 1; i <= 6; ++i) pts.push_back(V3(0.3 * i, 0, 0.1));
  for (int i = 1; i <= 6; ++i) pts.push_back(V3(1.8, 0.3 * i, 0.1));
  for (int i = 0; i < 3; ++i) pts.push_back(V3(1.8, 1.8, 0.1));
  const Trajectory tr(spline_of(pts), {}, 0.0, GroundJudge{}, 0.7);
  EXPECT_NEAR(tr.sample(0.0).yaw, 0.7, 1e-12);  // at rest: the initial yaw
  for (double t = 0.0; t <= tr.duration(); t += 0.01) {
    const Setpoint sp = tr.sample(t);
    ASSERT_EQ(sp.mode, Mode::Ground);
    if (sp.v.head<2>().norm() > 0.1) {
      EXPECT_NEAR(std::remainder(sp.yaw - std::atan2(sp.v.y(), sp.v.x()), 2 * kPi), 0.0, 0.05) << t;
    }
  }
  EXPECT_NEAR(tr.sample(tr.end_time()).yaw, kPi / 2, 0.05);  // held after stopping
}

TEST(Trajectory, AerialYawLooksAheadWithARateLimit) {
  // Fly +x then reverse to -x: the look-ahead target flips by pi; the yaw may turn only pi rad/s.
  std::vector<V3> pts;
  for (int i = 0; i < 10; ++i) pts.push_back(V3(0.3 * i, 0, 1.0));
  for (int i = 1; i < 10; ++i) pts.push_back(V3(2.7, 0.3 * i, 1.0));
  const Trajectory tr(spline_of(pts), {}, 0.0, GroundJudge{}, 0.0);
  double prev = tr.sample(0.0).yaw;
  for (double t = 0.01; t <= tr.duration(); t += 0.01) {
    const Setpoint sp = tr.sample(t);
    ASSERT_EQ(sp.mode, Mode::Aerial);
    EXPECT_LE(std::abs(std::remainder(sp.yaw - prev, 2 * kPi)), kPi * 0.01 + 1e-9) << t;
    prev = sp.yaw;
  }
  EXPECT_NEAR(tr.sample(0.5).yaw, 0.0, 0.1);                   // heading +x, looking ahead
  EXPECT_NEAR(tr.sample(tr.end_time()).yaw, kPi / 2, 0.1);     // turned to +y
}

TEST(Trajectory, EnergyIsTheEnergyBreakdownOfItsModes) {
  const EnergyModel e;
  const Trajectory ground(spline_of(line(V3(0, 0, 0.1), V3(3, 0, 0.1), 10)), {}, 0.0);
  EXPECT_NEAR(ground.energy(e), e.drive_power_w * ground.duration(), 1e-6);
  std::vector<V3> pts = line(V3(0, 0, 0.1), V3(4, 0, 0.1), 12);
  std::vector<Mode> modes(12, Mode::Ground);
  pts[6].z() = 1.0;
  modes[6] = Mode::Aerial;
  const Trajectory hop(spline_of(pts), modes, 0.0);
  const EnergyBreakdown b = hop.energy_breakdown(e);
  EXPECT_EQ(b.takeoffs, 1);
  EXPECT_EQ(b.landings, 1);
  EXPECT_NEAR(b.fly_time_s, 4 * 0.25, 0.011);  // spans 3..6
  EXPECT_NEAR(hop.energy(e), b.total_j(), 1e-9);
  EXPECT_NEAR(b.total_j(), e.drive_power_w * b.drive_time_s + e.fly_power_w * b.fly_time_s + e.takeoff_energy_j +
                               e.landing_energy_j, 1e-6);
}

TEST(Trajectory, CollisionCheckCoversTheWholeDuration) {
  const Aabb region{V3(-1, -2, 0), V3(7, 2, 2.6)};
  test::GridMap grid(region);
  grid.fill_box(V3(4.4, -0.3, 0.0), V3(4.6, 0.3, 1.0));  // in the last third
  grid.finalize();
  const Trajectory tr(spline_of(line(V3(0, 0, 0.1), V3(6, 0, 0.1), 20)), {}, 2.0);
  const CollisionReport c = tr.check_collision(grid, RobotBody{}, 0.01);
  EXPECT_FALSE(c.collision_free);
  EXPECT_GT(c.first_collision_t - tr.start_time(), 0.6 * tr.duration());
  EXPECT_NEAR(c.first_collision_p.x(), 4.2, 0.1);  // the body's front meets the box
  EXPECT_TRUE(tr.check_collision(grid, RobotBody{}, 0.01, tr.end_time() - 0.05).collision_free);
  // The body, not the centre, and its yaw: 0.25 m beside the box the aligned 0.4 m body is free,
  // the 45-degree one (half extent 0.28 m) is not.
  EXPECT_TRUE(body_collides(grid, RobotBody{}, V3(4.5, 0.0, 0.1), 0.0));
  EXPECT_FALSE(body_collides(grid, RobotBody{}, V3(4.5, 0.55, 0.1), 0.0));
  EXPECT_TRUE(body_collides(grid, RobotBody{}, V3(4.5, 0.55, 0.1), kPi / 4));
  EXPECT_TRUE(body_collides(grid, RobotBody{}, V3(4.5, 0.55, 0.1), kPi / 4, 0));  // per-cell queries agree
  EXPECT_FALSE(body_collides(grid, RobotBody{}, V3(4.5, 0.55, 0.1), 0.0, 0));
}

TEST(Trajectory, StopTrajectoryHoldsThePosition) {
  const Trajectory s = Trajectory::stop_at(V3(1, 2, 0.1), Mode::Ground, 3.0, 0.4);
  EXPECT_NEAR(s.duration(), 3.0, 1e-12);
  EXPECT_LE((s.sample(3.5).p - V3(1, 2, 0.1)).norm(), 1e-12);
  EXPECT_EQ(s.sample(3.5).v.norm(), 0.0);
  EXPECT_NEAR(s.sample(4.0).yaw, 0.4, 1e-12);
}

}  // namespace
}  // namespace henav::plan
