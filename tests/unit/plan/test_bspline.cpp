// UniformBspline property tests: evaluation against de Boor and the Cox-de Boor recursion,
// derivatives against finite differences, fitting, feasibility and time re-allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "backend_test_util.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/bspline.hpp"

namespace henav::plan {
namespace {

// Cox-de Boor basis N_{j,p}(t) by recursion (independent of both library evaluators).
double cox_de_boor(const std::vector<double>& u, int j, int p, double t) {
  if (p == 0) return (u[j] <= t && t < u[j + 1]) ? 1.0 : 0.0;
  double a = 0.0, b = 0.0;
  const double d1 = u[j + p] - u[j], d2 = u[j + p + 1] - u[j + 1];
  if (d1 > 0.0) a = (t - u[j]) / d1 * cox_de_boor(u, j, p - 1, t);
  if (d2 > 0.0) b = (u[j + p + 1] - t) / d2 * cox_de_boor(u, j + 1, p - 1, t);
  return a + b;
}

std::vector<double> uniform_knots(int n, int degree, double dt, double t0) {
  std::vector<double> u(static_cast<std::size_t>(n + degree + 1));
  for (int k = 0; k <= n + degree; ++k) u[static_cast<std::size_t>(k)] = t0 + (k - degree) * dt;
  return u;
}

TEST(UniformBspline, EvaluationMatchesDeBoorAndCoxDeBoor) {
  std::mt19937 rng(test::test_seed());
  for (int degree = 0; degree <= 3; ++degree) {
    const int n = 9;
    const double dt = 0.3, t0 = 1.5;
    const Eigen::MatrixXd q = test::random_control_points(rng, n);
    const UniformBspline s(q, dt, degree, t0);
    const auto knots = uniform_knots(n, degree, dt, t0);
    for (int k = 0; k <= 200; ++k) {
      const double t = t0 + s.duration() * k / 200.0 * 0.999999;
      const Eigen::Vector3d p = s.evaluate(t);
      const Eigen::Vector3d ref = de_boor(q, knots, degree, t);
      Eigen::Vector3d cdb = Eigen::Vector3d::Zero();
      for (int j = 0; j < n; ++j) cdb += cox_de_boor(knots, j, degree, t) * q.col(j);
      EXPECT_LT((p - ref).norm(), 1e-12) << "degree " << degree << " t " << t << " seed " << test::test_seed();
      EXPECT_LT((p - cdb).norm(), 1e-12) << "degree " << degree << " t " << t;
    }
  }
}

TEST(UniformBspline, DurationAndClamping) {
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(3, 7);
  for (int i = 0; i < 7; ++i) q(0, i) = i;
  const UniformBspline s(q, 0.5, 3, 2.0);
  EXPECT_DOUBLE_EQ(s.duration(), 2.0);
  EXPECT_DOUBLE_EQ(s.end_time(), 4.0);
  // A linear polygon gives a linear curve: x(t0) = 1, x(end) = 5.
  EXPECT_NEAR(s.evaluate(2.0).x(), 1.0, 1e-12);
  EXPECT_NEAR(s.evaluate(4.0).x(), 5.0, 1e-12);
  EXPECT_NEAR(s.evaluate(-10.0).x(), 1.0, 1e-12);
  EXPECT_NEAR(s.evaluate(99.0).x(), 5.0, 1e-12);
  EXPECT_TRUE(s.evaluate(std::nan("")).allFinite());
}

TEST(UniformBspline, DerivativesMatchFiniteDifferences) {
  std::mt19937 rng(test::test_seed() + 1);
  const Eigen::MatrixXd q = test::random_control_points(rng, 12);
  const UniformBspline pos(q, 0.24);
  const UniformBspline vel = pos.derivative();
  const UniformBspline acc = vel.derivative();
  const UniformBspline jerk = acc.derivative();
  EXPECT_EQ(vel.degree(), 2);
  EXPECT_EQ(jerk.degree(), 0);
  EXPECT_DOUBLE_EQ(vel.duration(), pos.duration());
  const double h = 1e-6;
  for (int k = 1; k < 100; ++k) {
    const double t = pos.duration() * k / 100.0 + 1e-3;  // off the knots (jerk jumps there)
    const Eigen::Vector3d fd_v = (pos.evaluate(t + h) - pos.evaluate(t - h)) / (2 * h);
    const Eigen::Vector3d fd_a = (vel.evaluate(t + h) - vel.evaluate(t - h)) / (2 * h);
    const Eigen::Vector3d fd_j = (acc.evaluate(t + h) - acc.evaluate(t - h)) / (2 * h);
    EXPECT_LT((fd_v - vel.evaluate(t)).norm(), 1e-6 * (1 + fd_v.norm()));
    EXPECT_LT((fd_a - acc.evaluate(t)).norm(), 1e-5 * (1 + fd_a.norm()));
    EXPECT_LT((fd_j - jerk.evaluate(t)).norm(), 1e-4 * (1 + fd_j.norm()));
  }
}

TEST(UniformBspline, FittingReproducesPointsAndBoundary) {
  std::mt19937 rng(test::test_seed() + 2);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  // Samples of a smooth curve; the fit has K + 2 unknowns for K + 4 equations, so it is exact
  // only up to least squares: compare to the points within a tight tolerance.
  const double ts = 0.24;
  std::vector<Eigen::Vector3d> pts;
  for (int k = 0; k < 20; ++k) {
    const double t = k * ts;
    pts.emplace_back(0.8 * t, std::sin(t), 1.0 + 0.2 * std::cos(2 * t));
  }
  BoundaryDerivatives bd;
  bd.start_vel = Eigen::Vector3d(0.8, 1.0, 0.0);
  bd.end_vel = Eigen::Vector3d(0.8, std::cos(19 * ts), -0.4 * std::sin(2 * 19 * ts));
  bd.start_acc = Eigen::Vector3d(0.0, 0.0, -0.8);
  bd.end_acc = Eigen::Vector3d(0.0, -std::sin(19 * ts), -0.8 * std::cos(2 * 19 * ts));
  const Eigen::MatrixXd q = UniformBspline::parameterize_to_bspline(ts, pts, bd);
  ASSERT_EQ(q.cols(), 22);
  const UniformBspline s(q, ts);
  EXPECT_NEAR(s.duration(), 19 * ts, 1e-12);
  for (int k = 0; k < 20; ++k) EXPECT_LT((s.evaluate(k * ts) - pts[k]).norm(), 5e-3) << k;
  const UniformBspline v = s.derivative(), a = v.derivative();
  EXPECT_LT((v.evaluate(0.0) - bd.start_vel).norm(), 0.05);
  EXPECT_LT((v.evaluate(s.duration()) - bd.end_vel).norm(), 0.05);
  EXPECT_LT((a.evaluate(0.0) - bd.start_acc).norm(), 0.3);

  // Consistent data (a spline's own knot points and derivatives) is reproduced exactly.
  const Eigen::MatrixXd q0 = test::random_control_points(rng, 10);
  const UniformBspline s0(q0, ts);
  std::vector<Eigen::Vector3d> knots_pts;
  for (int k = 0; k <= 7; ++k) knots_pts.push_back(s0.evaluate(k * ts));
  BoundaryDerivatives bd0;
  bd0.start_vel = s0.derivative().evaluate(0.0);
  bd0.end_vel = s0.derivative().evaluate(s0.duration());
  bd0.start_acc = s0.derivative().derivative().evaluate(0.0);
  bd0.end_acc = s0.derivative().derivative().evaluate(s0.duration());
  const Eigen::MatrixXd q1 = UniformBspline::parameterize_to_bspline(ts, knots_pts, bd0);
  EXPECT_LT((q1 - q0).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(UniformBspline, RejectsBadInput) {
  EXPECT_THROW(UniformBspline(Eigen::MatrixXd::Zero(3, 3), 0.1), Error);
  EXPECT_THROW(UniformBspline(Eigen::MatrixXd::Zero(3, 5), 0.0), Error);
  EXPECT_THROW(UniformBspline(Eigen::MatrixXd::Zero(2, 5), 0.1), Error);
  EXPECT_THROW(UniformBspline(Eigen::MatrixXd::Zero(3, 5), 0.1, 4), Error);
  std::vector<Eigen::Vector3d> one{Eigen::Vector3d::Zero()};
  EXPECT_THROW(UniformBspline::parameterize_to_bspline(0.1, one, {}), Error);
  std::vector<Eigen::Vector3d> bad{Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(std::nan(""))};
  EXPECT_THROW(UniformBspline::parameterize_to_bspline(0.1, bad, {}), Error);
}

TEST(UniformBspline, FeasibilityCheckAndRatio) {
  // Straight line at 0.5 m per 0.1 s = 5 m/s along x.
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(3, 10);
  for (int i = 0; i < 10; ++i) q(0, i) = 0.5 * i;
  const UniformBspline s(q, 0.1);
  const FeasibilityReport r = s.check_feasibility(2.0, 3.0, 0.05);
  EXPECT_FALSE(r.feasible);
  EXPECT_NEAR(r.max_vel, 5.0, 1e-9);
  EXPECT_NEAR(r.ratio, 2.5, 1e-9);
  const UniformBspline slow(q, 0.5);  // 1 m/s
  EXPECT_TRUE(slow.check_feasibility(2.0, 3.0, 0.05).feasible);
  // Within the tolerance: 2.09 m/s passes with 5 %.
  Eigen::MatrixXd q2 = q * (2.09 * 0.1 / 0.5);
  EXPECT_TRUE(UniformBspline(q2, 0.1).check_feasibility(2.0, 3.0, 0.05).feasible);
}

TEST(UniformBspline, CurveAtStartJudgesTheStartsFixedPointsOnTheCurve) {
  std::mt19937 rng(test::test_seed() + 11);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 5 + trial % 12;
    const double dt = 0.1 + 0.02 * (trial % 7);
    const UniformBspline s(test::random_control_points(rng, n, 0.4, 0.3), dt);
    const FeasibilityReport poly = s.check_feasibility(2.0, 3.0, 0.05);
    const FeasibilityReport start = s.check_feasibility(2.0, 3.0, 0.05, VelocityCheck::CurveAtStart);
    // Reference: the curve sampled densely over the first two segments, the polygon after them.
    const Eigen::MatrixXd& q = s.control_points();
    double polygon_rest = 0.0;
    for (int i = 2; i + 1 < n; ++i)
      polygon_rest = std::max(polygon_rest, ((q.col(i + 1) - q.col(i)) / dt).cwiseAbs().maxCoeff());
    const UniformBspline v = s.derivative();
    double sampled = 0.0;
    const int steps = 4000;
    for (int k = 0; k <= steps; ++k)
      sampled = std::max(sampled, v.evaluate(s.start_time() + 2.0 * dt * k / steps).cwiseAbs().maxCoeff());
    const double ref = std::max(sampled, polygon_rest);
    EXPECT_GE(start.max_vel, ref - 1e-9) << "trial " << trial;
    EXPECT_LE(start.max_vel, ref + 1e-3 * std::max(1.0, ref)) << "trial " << trial;
    EXPECT_LE(start.max_vel, poly.max_vel + 1e-12) << "trial " << trial;
    EXPECT_EQ(start.max_acc, poly.max_acc) << "trial " << trial;
  }
}

TEST(UniformBspline, CurveAtStartPassesAFastStartThatOnlyThePolygonExceeds) {
  // Braking from 1.9 m/s at 2.9 m/s^2 (within 2 and 3 m/s^2 plus 5 %): the first velocity control
  // point v0 - a0 * dt / 2 is -2.335 m/s, above the limit, though the curve never is.
  const double v0 = -1.9, a0 = 2.9, dt = 0.3;
  std::vector<Eigen::Vector3d> pts;
  for (int k = 0; k <= 3; ++k) {
    const double t = k * dt;
    pts.emplace_back(v0 * t + 0.5 * a0 * t * t, 0.0, 1.0);
  }
  BoundaryDerivatives bd;
  bd.start_vel = Eigen::Vector3d(v0, 0.0, 0.0);
  bd.start_acc = Eigen::Vector3d(a0, 0.0, 0.0);
  bd.end_vel = Eigen::Vector3d(v0 + a0 * 3 * dt, 0.0, 0.0);
  bd.end_acc = bd.start_acc;
  const UniformBspline s(UniformBspline::parameterize_to_bspline(dt, pts, bd), dt);
  const FeasibilityReport poly = s.check_feasibility(2.0, 3.0, 0.05);
  const FeasibilityReport curve = s.check_feasibility(2.0, 3.0, 0.05, VelocityCheck::CurveAtStart);
  EXPECT_FALSE(poly.feasible);
  EXPECT_NEAR(poly.max_vel, -v0 + a0 * dt / 2, 1e-6);
  EXPECT_TRUE(curve.feasible) << "max |v| " << curve.max_vel << ", max |a| " << curve.max_acc;
  EXPECT_NEAR(curve.max_vel, -v0, 1e-6);
  EXPECT_DOUBLE_EQ(curve.ratio, 1.0);
}

TEST(UniformBspline, ReallocateTimeSlowsDownAndKeepsShape) {
  std::mt19937 rng(test::test_seed() + 3);
  Eigen::MatrixXd q = test::random_control_points(rng, 16, 0.6, 0.1);
  const UniformBspline s(q, 0.2);
  const FeasibilityReport r = s.check_feasibility(2.0, 3.0, 0.05);
  ASSERT_GT(r.ratio, 1.0);
  BoundaryDerivatives bd;
  bd.start_vel = s.derivative().evaluate(0.0);
  bd.end_vel = s.derivative().evaluate(s.duration());
  bd.start_acc = s.derivative().derivative().evaluate(0.0);
  bd.end_acc = s.derivative().derivative().evaluate(s.duration());
  std::vector<Eigen::Vector3d> samples;
  const UniformBspline t = s.reallocate_time(r.ratio, bd, &samples);
  EXPECT_EQ(t.num_control_points(), s.num_control_points());
  EXPECT_EQ(samples.size(), static_cast<std::size_t>(s.num_control_points() - 2));
  EXPECT_GT(t.duration(), s.duration() * 1.05);
  // Slower in the middle (EGO keeps the first and last knots, and so the boundary speed).
  const double mid_old = s.derivative().evaluate(0.5 * s.duration()).norm();
  const double mid_new = t.derivative().evaluate(0.5 * t.duration()).norm();
  EXPECT_LT(mid_new, mid_old / (1.0 + 0.5 * (r.ratio - 1.0)));
  // Same start and end point, path close to the original.
  EXPECT_LT((t.evaluate(0.0) - s.evaluate(0.0)).norm(), 0.05);
  EXPECT_LT((t.evaluate(t.duration()) - s.evaluate(s.duration())).norm(), 0.05);
  // Ratio <= 1 keeps the timing.
  const UniformBspline same = s.reallocate_time(1.0, bd);
  EXPECT_NEAR(same.duration(), s.duration(), 1e-12);
}

}  // namespace
}  // namespace henav::plan
