// The ESDF baseline's cost terms: central-difference gradients on seeded control points, and
// zero-cost cases.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "henav/map/esdf.hpp"
#include "henav/plan/baselines.hpp"
#include "plan_test_util.hpp"

namespace henav::plan {
namespace {

// Central differences of term.evaluate() against its analytic gradient (relative 1e-5).
void expect_gradient(CostTerm& term, const Eigen::MatrixXd& q0, double h = 1e-6, double tol = 1e-5) {
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, q0.cols()), scratch = g;
  term.evaluate(q0, g);
  double gmax = 0.0;
  for (Eigen::Index c = 0; c < q0.cols(); ++c)
    for (int a = 0; a < 3; ++a) {
      Eigen::MatrixXd qp = q0, qm = q0;
      qp(a, c) += h;
      qm(a, c) -= h;
      scratch.setZero();
      const double fp = term.evaluate(qp, scratch);
      scratch.setZero();
      const double fm = term.evaluate(qm, scratch);
      const double fd = (fp - fm) / (2.0 * h);
      gmax = std::max(gmax, std::abs(fd));
      EXPECT_NEAR(g(a, c), fd, tol * std::max(1.0, std::abs(fd))) << term.name() << " col " << c << " axis " << a;
    }
  EXPECT_GT(gmax, 0.0) << term.name() << ": the case must exercise the term";
}

TEST(BaselineCosts, SquaredFeasibilityGradient) {
  std::mt19937 rng(static_cast<std::uint32_t>(test::test_seed()));
  std::normal_distribution<double> N(0.0, 0.6);
  CostContext ctx;
  ctx.dt = 0.25;
  SquaredFeasibilityCost term(1e-2);
  term.set_context(&ctx);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::MatrixXd q(3, 12);
    for (Eigen::Index c = 0; c < q.cols(); ++c) q.col(c) = Eigen::Vector3d(0.5 * c, 0.0, 1.0) + Eigen::Vector3d(N(rng), N(rng), N(rng));
    expect_gradient(term, q);
  }
  // Within the limits: zero.
  Eigen::MatrixXd slow(3, 8);
  for (Eigen::Index c = 0; c < 8; ++c) slow.col(c) = Eigen::Vector3d(0.1 * c, 0.0, 0.0);
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 8);
  EXPECT_DOUBLE_EQ(term.evaluate(slow, g), 0.0);
  EXPECT_DOUBLE_EQ(g.norm(), 0.0);
}

TEST(BaselineCosts, EndpointGradientAndZeroAtTheGoal) {
  EndpointCost term(0.01);
  term.set_goal(Eigen::Vector3d(3.0, 1.0, 0.5));
  Eigen::MatrixXd q = Eigen::MatrixXd::Random(3, 9);
  expect_gradient(term, q);
  q.rightCols(3).colwise() = Eigen::Vector3d(3.0, 1.0, 0.5);
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 9);
  EXPECT_NEAR(term.evaluate(q, g), 0.0, 1e-24);
}

TEST(BaselineCosts, EsdfDistanceGradientOnARandomField) {
  std::mt19937 rng(static_cast<std::uint32_t>(test::test_seed()) + 3u);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const Eigen::Vector3i n(30, 20, 12);
  std::vector<std::uint8_t> occ(static_cast<std::size_t>(n.prod()));
  for (auto& o : occ) o = U(rng) < 0.04 ? 1 : 0;
  map::Esdf esdf;
  ASSERT_TRUE(esdf.build_from_grid(occ, n, 0.1, Eigen::Vector3d::Zero()).is_ok());
  EsdfDistanceCost term(5.0, 0.4);
  term.set_field(&esdf);
  int exercised = 0;
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::MatrixXd q(3, 10);
    for (Eigen::Index c = 0; c < q.cols(); ++c) {
      // Keep points off the cell-centre planes, where the trilinear gradient jumps.
      Eigen::Vector3d u;
      for (int a = 0; a < 3; ++a) u[a] = 1.0 + std::floor(U(rng) * (n[a] - 2)) + 0.55 + 0.9 * U(rng);
      q.col(c) = u * 0.1;
    }
    Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 10);
    if (term.evaluate(q, g) > 0.0) ++exercised;
    expect_gradient(term, q, 1e-7, 2e-5);
  }
  EXPECT_GT(exercised, 5);
  // Far from every obstacle: zero cost.
  std::vector<std::uint8_t> one(static_cast<std::size_t>(n.prod()), 0);
  one[0] = 1;
  ASSERT_TRUE(esdf.build_from_grid(one, n, 0.1, Eigen::Vector3d::Zero()).is_ok());
  Eigen::MatrixXd far(3, 5);
  far.colwise() = Eigen::Vector3d(2.5, 1.5, 1.0);
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(3, 5);
  EXPECT_DOUBLE_EQ(term.evaluate(far, g), 0.0);
}

}  // namespace
}  // namespace henav::plan
