// Cost terms: finite-difference gradient checks on random control points and zero-cost cases.
// Suites are named CostTerm<Name>.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "backend_test_util.hpp"
#include "henav/plan/costs/collision.hpp"
#include "henav/plan/costs/curvature.hpp"
#include "henav/plan/costs/feasibility.hpp"
#include "henav/plan/costs/fitness.hpp"
#include "henav/plan/costs/smoothness.hpp"

namespace henav::plan {
namespace {

constexpr double kTol = 1e-5;

Eigen::MatrixXd straight_line(int n, double spacing, double z = 1.0) {
  Eigen::MatrixXd q(3, n);
  for (int i = 0; i < n; ++i) q.col(i) = Eigen::Vector3d(spacing * i, 0.0, z);
  return q;
}

TEST(CostTermSmoothness, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(test::test_seed());
  SmoothnessCost term(1.7);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::MatrixXd q = test::random_control_points(rng, 12);
    EXPECT_LT(test::fd_gradient_error(term, q), kTol) << "seed " << test::test_seed();
  }
  EXPECT_EQ(term.name(), "smoothness");
}

TEST(CostTermSmoothness, ZeroOnStraightUniformLine) {
  SmoothnessCost term;
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 10);
  EXPECT_NEAR(term.evaluate(straight_line(10, 0.4), g), 0.0, 1e-20);
  EXPECT_LT(g.cwiseAbs().maxCoeff(), 1e-12);
}

TEST(CostTermSmoothness, WeightScalesCostAndGradient) {
  std::mt19937 rng(test::test_seed() + 9);
  const Eigen::MatrixXd q = test::random_control_points(rng, 8);
  SmoothnessCost a(1.0), b(3.0);
  Eigen::MatrixXd ga = Eigen::MatrixXd::Zero(3, 8), gb = ga;
  const double ca = a.evaluate(q, ga), cb = b.evaluate(q, gb);
  EXPECT_NEAR(cb, 3.0 * ca, 1e-12 * (1 + cb));
  EXPECT_LT((gb - 3.0 * ga).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_NEAR(b.last_value(), ca, 1e-12 * (1 + ca));
}

TEST(CostTermFeasibility, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(test::test_seed() + 1);
  CostContext ctx;
  ctx.dt = 0.15;
  ctx.max_vel = 1.0;
  ctx.max_acc = 2.0;
  ctx.max_jerk = 4.0;
  for (bool jerk : {false, true}) {
    FeasibilityCost term(0.1, jerk);
    term.set_context(&ctx);
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::MatrixXd q = test::random_control_points(rng, 12, 0.4, 0.2);
      ASSERT_GT(test::term_cost(term, q), 0.0);  // the limits are exceeded: the test means something
      EXPECT_LT(test::fd_gradient_error(term, q, 1e-7), kTol) << "jerk " << jerk << " seed " << test::test_seed();
    }
  }
}

TEST(CostTermFeasibility, ZeroWithinLimits) {
  CostContext ctx;  // dt 0.24, v 2, a 3
  FeasibilityCost term(0.1, true);
  term.set_context(&ctx);
  const Eigen::MatrixXd q = straight_line(12, 0.4);  // 1.67 m/s, no acceleration
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 12);
  EXPECT_EQ(term.evaluate(q, g), 0.0);
  EXPECT_EQ(g.cwiseAbs().maxCoeff(), 0.0);
}

TEST(CostTermFeasibility, EgoVelocityScaling) {
  // One axis over the limit by e: cost e^2 / ts^2 (EGO's ts scaling), weighted.
  CostContext ctx;
  ctx.dt = 0.5;
  ctx.max_vel = 1.0;
  FeasibilityCost term(1.0);
  term.set_context(&ctx);
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(3, 2);
  q(0, 1) = 0.75;  // v = 1.5, e = 0.5
  EXPECT_NEAR(test::term_cost(term, q), 0.25 / 0.25, 1e-12);
}

TEST(CostTermCollision, PenaltyIsC2AtClearance) {
  const double sf = 0.5;
  double d_lo = 0, d_hi = 0;
  const double lo = CollisionCost::penalty(sf - 1e-9, sf, &d_lo);
  const double hi = CollisionCost::penalty(sf + 1e-9, sf, &d_hi);
  EXPECT_NEAR(lo, hi, 1e-8);
  EXPECT_NEAR(d_lo, d_hi, 1e-7);
  double d0 = 1;
  EXPECT_EQ(CollisionCost::penalty(-0.1, sf, &d0), 0.0);
  EXPECT_EQ(d0, 0.0);
}

TEST(CostTermCollision, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(test::test_seed() + 2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  CollisionCost term(0.5, 0.5);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::MatrixXd q = test::random_control_points(rng, 10);
    term.reset(q.cols());
    for (int i = 3; i < 7; ++i)
      for (int k = 0; k < 2; ++k) {
        PvPair pr;
        pr.v = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
        // Surfaces at random depth: covers the free, cubic and quadratic branches.
        pr.p = q.col(i) - pr.v * (0.8 * u(rng));
        term.add_pair(i, pr);
      }
    ASSERT_GT(test::term_cost(term, q), 0.0);
    EXPECT_LT(test::fd_gradient_error(term, q), kTol) << "seed " << test::test_seed();
  }
}

TEST(CostTermCollision, ZeroBeyondClearanceAndWithoutPairs) {
  CollisionCost term;
  const Eigen::MatrixXd q = straight_line(8, 0.4);
  term.reset(8);
  EXPECT_EQ(test::term_cost(term, q), 0.0);
  PvPair pr;
  pr.v = Eigen::Vector3d::UnitY();
  pr.p = q.col(4) - 0.6 * pr.v;  // D = 0.6 > sf
  term.add_pair(4, pr);
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 8);
  EXPECT_EQ(term.evaluate(q, g), 0.0);
  EXPECT_EQ(g.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(term.total_pairs(), 1u);
  term.clear_pairs();
  EXPECT_EQ(term.total_pairs(), 0u);
}

TEST(CostTermCurvature, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(test::test_seed() + 3);
  CostContext ctx;
  ctx.ground.assign(12, 1);
  ctx.ground[10] = 0;  // an aerial point breaks the run
  CurvatureCost term(0.1, 0.5);
  term.set_context(&ctx);
  int checked = 0;
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::MatrixXd q = test::random_control_points(rng, 12, 0.4, 0.25);
    q.row(2).setConstant(0.1);
    if (test::term_cost(term, q) <= 0.0) continue;
    ++checked;
    EXPECT_LT(test::fd_gradient_error(term, q, 1e-7), kTol) << "seed " << test::test_seed();
  }
  EXPECT_GT(checked, 5);
}

TEST(CostTermCurvature, KnownValueAndSignsOfTurn) {
  // A 90 degree turn with |a| = 1: kappa = pi/2, cost (pi/2 - 0.5)^2, left or right alike.
  CostContext ctx;
  ctx.ground.assign(3, 1);
  CurvatureCost term(1.0, 0.5);
  term.set_context(&ctx);
  Eigen::MatrixXd left(3, 3), right(3, 3);
  left << 0, 1, 1, 0, 0, 1, 0.1, 0.1, 0.1;
  right << 0, 1, 1, 0, 0, -1, 0.1, 0.1, 0.1;
  const double want = std::pow(M_PI / 2 - 0.5, 2);
  EXPECT_NEAR(test::term_cost(term, left), want, 1e-12);
  EXPECT_NEAR(test::term_cost(term, right), want, 1e-12);
  EXPECT_LT(test::fd_gradient_error(term, left, 1e-7), kTol);
  EXPECT_LT(test::fd_gradient_error(term, right, 1e-7), kTol);
}

// Near rest (segments under l0 = 5 % of max_vel * dt) the turn angle is noise: the run fades
// out smoothly, so the cost stays bounded and its gradient matches finite differences in the
// fade band too. Before, a rest-to-rest end (last points ~1e-4 m apart) made kappa explode and
// NLopt's line search fail (141 of 1774 solver runs in BM_AgPlan*, now 0).
TEST(CostTermCurvature, FadesOutNearRest) {
  CostContext ctx;
  ctx.ground.assign(3, 1);
  CurvatureCost term(1.0, 0.5);
  term.set_context(&ctx);
  const double l0 = CurvatureCost::kRestSpeedFraction * ctx.max_vel * ctx.dt;
  const auto turn = [](double la, double lb) {  // a along x, then a 90 degree left turn
    Eigen::MatrixXd q(3, 3);
    q << 0, la, la, 0, 0, lb, 0.1, 0.1, 0.1;
    return q;
  };
  const auto full = [&](double la) { return std::pow(M_PI / 2 / la - 0.5, 2); };
  EXPECT_EQ(test::term_cost(term, turn(1e-4, 0.4)), 0.0);  // |a| below l0
  EXPECT_EQ(test::term_cost(term, turn(0.4, 1e-4)), 0.0);  // |b| below l0
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 3);
  term.evaluate(turn(0.4, 1e-4), g);
  EXPECT_EQ(g.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NEAR(test::term_cost(term, turn(2.0 * l0, 0.4)), full(2.0 * l0), 1e-9 * full(2.0 * l0));  // weight 1
  const double mid = test::term_cost(term, turn(1.5 * l0, 0.4));  // weight 1/2
  EXPECT_NEAR(mid, 0.5 * full(1.5 * l0), 1e-9 * full(1.5 * l0));
  for (const double la : {1.1 * l0, 1.5 * l0, 1.9 * l0}) {
    EXPECT_LT(test::fd_gradient_error(term, turn(la, 0.3), 1e-7), 1e-4) << "|a| = " << la;
  }
  for (const double lb : {1.2 * l0, 1.7 * l0}) {
    EXPECT_LT(test::fd_gradient_error(term, turn(0.05, lb), 1e-7), 1e-4) << "|b| = " << lb;
  }
}

TEST(CostTermCurvature, ZeroOnStraightOrAerial) {
  CostContext ctx;
  ctx.ground.assign(10, 1);
  CurvatureCost term;
  term.set_context(&ctx);
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 10);
  EXPECT_EQ(term.evaluate(straight_line(10, 0.4, 0.1), g), 0.0);  // phi = 0: no singularity
  EXPECT_TRUE(g.allFinite());
  EXPECT_EQ(g.cwiseAbs().maxCoeff(), 0.0);
  // Sharp turns on aerial points cost nothing.
  CostContext air;
  term.set_context(&air);
  Eigen::MatrixXd zig(3, 4);
  zig << 0, 1, 1, 2, 0, 0, 1, 1, 1, 1, 1, 1;
  EXPECT_EQ(test::term_cost(term, zig), 0.0);
}

TEST(CostTermFitness, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(test::test_seed() + 4);
  FitnessCost term(1.0);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::MatrixXd q = test::random_control_points(rng, 12);
    const Eigen::MatrixXd r = test::random_control_points(rng, 12);
    std::vector<Eigen::Vector3d> ref;
    for (int k = 0; k < 10; ++k) ref.push_back((r.col(k) + 4 * r.col(k + 1) + r.col(k + 2)) / 6.0);
    term.set_reference(ref);
    ASSERT_GT(test::term_cost(term, q), 0.0);
    EXPECT_LT(test::fd_gradient_error(term, q), kTol) << "seed " << test::test_seed();
  }
}

TEST(CostTermFitness, ZeroOnReferenceAndAnisotropic) {
  std::mt19937 rng(test::test_seed() + 5);
  const Eigen::MatrixXd q = test::random_control_points(rng, 10);
  std::vector<Eigen::Vector3d> ref;
  for (int k = 0; k < 8; ++k) ref.push_back((q.col(k) + 4 * q.col(k + 1) + q.col(k + 2)) / 6.0);
  FitnessCost term;
  term.set_reference(ref);
  EXPECT_NEAR(test::term_cost(term, q), 0.0, 1e-24);
  // Along-track offset is 25x cheaper than cross-track (a^2 = 25, b^2 = 1).
  const Eigen::MatrixXd line = straight_line(10, 0.4);
  std::vector<Eigen::Vector3d> lref;
  for (int k = 0; k < 8; ++k) lref.push_back((line.col(k) + 4 * line.col(k + 1) + line.col(k + 2)) / 6.0);
  term.set_reference(lref);
  Eigen::MatrixXd along = line, cross = line;
  along(0, 5) += 0.06;
  cross(1, 5) += 0.06;
  EXPECT_NEAR(test::term_cost(term, cross) / test::term_cost(term, along), 25.0, 1e-9);
}

}  // namespace
}  // namespace henav::plan
