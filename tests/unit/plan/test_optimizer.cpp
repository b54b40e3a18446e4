// BsplineOptimizer: rebound out of collision, obstacle-free convergence, limits after
// refinement, ground points, whole-trajectory checks, and statuses for bad input and deadlines.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>

#include "backend_test_util.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/optimizer.hpp"

namespace henav::plan {
namespace {

// Control points of a straight line a -> b, spacing about `spacing`, fitted like EGO's init
// (parameterize_to_bspline) with the given boundary speed along the line.
Eigen::MatrixXd line_control_points(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double ts,
                                    double spacing = 0.4, double boundary_speed = 0.0) {
  const int k = std::max(2, static_cast<int>(std::ceil((b - a).norm() / spacing)) + 1);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < k; ++i) pts.push_back(a + (b - a) * (static_cast<double>(i) / (k - 1)));
  BoundaryDerivatives bd;
  bd.start_vel = bd.end_vel = (b - a).normalized() * boundary_speed;
  return UniformBspline::parameterize_to_bspline(ts, pts, bd);
}

// Densely sampled (1 cm) occupancy of the whole spline.
int colliding_samples(const map::OccupancyQuery& m, const OptimizeSummary& s) {
  const UniformBspline traj = s.trajectory();
  int hits = 0;
  const int samples = std::max(100, static_cast<int>(traj.duration() / 0.005));
  for (int k = 0; k <= samples; ++k)
    if (m.is_occupied_inflated(traj.evaluate(traj.duration() * k / samples))) ++hits;
  return hits;
}

bool succeeded(const OptimizeSummary& s) {
  return s.status == OptimizeStatus::Converged || s.status == OptimizeStatus::MaxIterations;
}

class BsplineOptimizerTest : public ::testing::Test {
 protected:
  BsplineOptimizerTest() : map_(test::test_map_options()) {
    test::fill_free(map_);
    problem_.map = &map_;
    problem_.knot_interval = OptimizerParams{}.knot_interval_for(problem_.limits.max_vel);
  }
  map::LocalMap map_;
  OptimizeProblem problem_;
};

TEST_F(BsplineOptimizerTest, PullsAStraightTrajectoryOutOfAnObstacle) {
  test::add_box(map_, {-0.3, -0.3, 0.0}, {0.3, 0.25, 2.5});  // pillar on the line
  const Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, 1.0}, {3.0, 0.0, 1.0}, problem_.knot_interval);
  OptimizeSummary init;
  init.control_points = q0;
  init.knot_interval = problem_.knot_interval;
  ASSERT_GT(colliding_samples(map_, init), 0);

  BsplineOptimizer opt;
  const OptimizeSummary s = opt.optimize(q0, problem_, Termination::never());
  EXPECT_TRUE(succeeded(s)) << to_string(s.status) << ": " << s.message;
  EXPECT_TRUE(s.collision_free);
  EXPECT_EQ(colliding_samples(map_, s), 0);
  EXPECT_GT(s.pairs, 0u);
  EXPECT_GT(s.iterations, 0);
  // Start and end state are pinned.
  // Start and end stay put (the refinement's least-squares re-fit may move them by millimetres).
  const UniformBspline init_traj(q0, problem_.knot_interval);
  EXPECT_LT((s.trajectory().evaluate(0.0) - init_traj.evaluate(0.0)).norm(), 5e-3);
  EXPECT_LT((s.trajectory().evaluate(s.trajectory().duration()) - init_traj.evaluate(init_traj.duration())).norm(), 5e-3);
  ASSERT_TRUE(s.term_costs.count("collision"));
  ASSERT_TRUE(s.term_costs.count("smoothness"));
  ASSERT_TRUE(s.term_costs.count("feasibility"));
}

// The guide budget bounds the work deterministically: a spent budget makes no more pairs and
// tries no restart; the same call twice gives the same result.
TEST_F(BsplineOptimizerTest, GuideBudgetBoundsTheWorkAndRepeats) {
  test::add_box(map_, {-0.3, -0.3, 0.0}, {0.3, 0.25, 2.5});  // pillar on the line
  const Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, 1.0}, {3.0, 0.0, 1.0}, problem_.knot_interval);
  const OptimizeSummary free_run = BsplineOptimizer().optimize(q0, problem_, Termination::never());
  ASSERT_GT(free_run.guide_expansions, 10u);
  EXPECT_FALSE(free_run.guide_budget_spent);

  OptimizerParams p;
  p.max_guide_expansions = 5;
  BsplineOptimizer opt(p);
  const OptimizeSummary a = opt.optimize(q0, problem_, Termination::never());
  const OptimizeSummary b = opt.optimize(q0, problem_, Termination::never());
  EXPECT_TRUE(a.guide_budget_spent);
  EXPECT_LE(a.guide_expansions, 5u);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.guide_expansions, b.guide_expansions);
  EXPECT_EQ(a.control_points, b.control_points);
  if (a.status == OptimizeStatus::Infeasible) {
    EXPECT_EQ(a.restarts, 0);
    EXPECT_NE(a.message.find("max_guide_expansions"), std::string::npos) << a.message;
  }
  // AG-Planner's default budget is set; EGO's (the optimiser's own default) is none.
  EXPECT_EQ(OptimizerParams{}.max_guide_expansions, 0u);
}

TEST_F(BsplineOptimizerTest, ConvergesWithoutObstacles) {
  const Eigen::MatrixXd q0 =
      line_control_points({-3.0, 0.0, 1.0}, {3.0, 1.0, 1.2}, problem_.knot_interval, 0.4, 1.5);
  BsplineOptimizer opt;
  const OptimizeSummary s = opt.optimize(q0, problem_, Termination::never());
  EXPECT_EQ(s.status, OptimizeStatus::Converged) << s.message;
  EXPECT_EQ(s.pairs, 0u);
  EXPECT_LT(s.term_costs.at("collision"), 1e-9);
  EXPECT_EQ(s.rebounds, 0);
  EXPECT_EQ(s.restarts, 0);
  EXPECT_TRUE(s.feasible);
}

TEST_F(BsplineOptimizerTest, RespectsLimitsAfterRefinement) {
  // 0.4 m per 0.1 s = 4 m/s with a stop at both ends: twice the velocity limit.
  test::add_box(map_, {-0.3, -0.3, 0.0}, {0.3, 0.25, 2.5});
  const double ts = 0.1;
  OptimizeProblem p = problem_;
  p.knot_interval = ts;
  const Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, 1.0}, {3.0, 0.0, 1.0}, ts);
  ASSERT_FALSE(UniformBspline(q0, ts).check_feasibility(2.0, 3.0, 0.05).feasible);
  BsplineOptimizer opt;
  const OptimizeSummary s = opt.optimize(q0, p, Termination::never());
  EXPECT_TRUE(succeeded(s)) << to_string(s.status) << ": " << s.message;
  EXPECT_GE(s.refine_rounds, 1);
  EXPECT_GT(s.knot_interval, ts);
  EXPECT_GT(s.time_ratio, 1.0);
  const FeasibilityReport r = s.trajectory().check_feasibility(2.0, 3.0, 0.05);
  EXPECT_TRUE(r.feasible) << "max v " << r.max_vel << " max a " << r.max_acc;
  EXPECT_TRUE(s.feasible);
  EXPECT_EQ(colliding_samples(map_, s), 0);
  EXPECT_TRUE(s.term_costs.count("fitness"));
}

TEST_F(BsplineOptimizerTest, AFastBrakingStartPassesTheLimitsJudgedOnTheCurve) {
  // An in-flight replan's start: 1.9 m/s, braking at 2.9 m/s^2 (both within the limits). Its
  // first velocity control point, v0 - a0 * ts / 2, is fixed with the start and above 2.1 m/s,
  // so EGO's control-polygon check can never pass, and each re-allocation raises it further.
  const double ts = problem_.knot_interval, v0 = 1.9, a0 = -2.9, t_brake = (v0 - 0.5) / -a0;
  std::vector<Eigen::Vector3d> pts;
  for (double t = 0.0; t <= 3.0 + 1e-9; t += ts) {
    const double tb = std::min(t, t_brake);
    pts.emplace_back(v0 * tb + 0.5 * a0 * tb * tb + 0.5 * (t - tb), 0.0, 1.0);
  }
  BoundaryDerivatives bd;
  bd.start_vel = Eigen::Vector3d(v0, 0.0, 0.0);
  bd.start_acc = Eigen::Vector3d(a0, 0.0, 0.0);
  bd.end_vel = Eigen::Vector3d(0.5, 0.0, 0.0);
  const Eigen::MatrixXd q0 = UniformBspline::parameterize_to_bspline(ts, pts, bd);
  ASSERT_GT((q0.col(1) - q0.col(0)).norm() / ts, 2.0 * 1.05);

  OptimizerParams at_start;
  at_start.velocity_check = VelocityCheck::CurveAtStart;
  const OptimizeSummary curve = BsplineOptimizer(at_start).optimize(q0, problem_, Termination::never());
  EXPECT_TRUE(succeeded(curve)) << to_string(curve.status) << ": " << curve.message;
  EXPECT_TRUE(curve.feasible);
  const UniformBspline v = curve.trajectory().derivative();
  for (double t = 0.0; t <= v.duration(); t += 0.005)
    EXPECT_LE(v.evaluate(v.start_time() + t).cwiseAbs().maxCoeff(), 2.0 * 1.05 + 1e-4) << "t " << t;

  ASSERT_EQ(OptimizerParams{}.velocity_check, VelocityCheck::ControlPolygon);  // EGO's, the default
  const OptimizeSummary polygon = BsplineOptimizer().optimize(q0, problem_, Termination::never());
  EXPECT_EQ(polygon.status, OptimizeStatus::Infeasible);
  EXPECT_NE(polygon.message.find("above the limits"), std::string::npos) << polygon.message;
}

TEST_F(BsplineOptimizerTest, KeepsGroundPointsAtGroundHeight) {
  test::add_box(map_, {-0.3, -0.3, 0.0}, {0.3, 0.25, 2.5});
  const double gh = problem_.ground_judge.ground_height;
  const Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, gh}, {3.0, 0.0, gh}, problem_.knot_interval);
  BsplineOptimizer opt;
  const OptimizeSummary s = opt.optimize(q0, problem_, Termination::never());
  EXPECT_TRUE(succeeded(s)) << to_string(s.status) << ": " << s.message;
  ASSERT_EQ(s.modes.size(), static_cast<std::size_t>(q0.cols()));
  for (Eigen::Index i = 0; i < s.control_points.cols(); ++i) {
    EXPECT_EQ(s.modes[static_cast<std::size_t>(i)], Mode::Ground);
    EXPECT_EQ(s.control_points(2, i), gh) << i;
  }
  EXPECT_EQ(colliding_samples(map_, s), 0);
  EXPECT_TRUE(s.term_costs.count("curvature"));
}

TEST_F(BsplineOptimizerTest, ExplicitModesOverrideHeight) {
  const Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, 0.15}, {3.0, 0.0, 0.15}, problem_.knot_interval);
  OptimizeProblem p = problem_;
  p.modes.assign(static_cast<std::size_t>(q0.cols()), Mode::Aerial);
  BsplineOptimizer opt;
  const OptimizeSummary s = opt.optimize(q0, p, Termination::never());
  EXPECT_TRUE(succeeded(s)) << s.message;
  EXPECT_EQ(s.modes.front(), Mode::Aerial);
  EXPECT_FALSE(s.term_costs.count("curvature"));
  p.modes.resize(3);
  EXPECT_EQ(opt.optimize(q0, p, Termination::never()).status, OptimizeStatus::InvalidInput);
}

TEST_F(BsplineOptimizerTest, ChecksTheWholeTrajectory) {
  // A pillar in the last third of the polygon: EGO checks only the first 2/3 and lets it through.
  test::add_box(map_, {2.7, -0.3, 0.0}, {3.3, 0.25, 2.5});
  const Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, 1.0}, {4.5, 0.0, 1.0}, problem_.knot_interval);
  BsplineOptimizer ours;
  const OptimizeSummary s = ours.optimize(q0, problem_, Termination::never());
  EXPECT_TRUE(succeeded(s)) << to_string(s.status) << ": " << s.message;
  EXPECT_EQ(colliding_samples(map_, s), 0);

  OptimizerParams ego;
  ego.check_whole_trajectory = false;
  BsplineOptimizer parity(ego);
  const OptimizeSummary se = parity.optimize(q0, problem_, Termination::never());
  EXPECT_GT(colliding_samples(map_, se), 0) << "EGO parity mode should show the 2/3 limitation; pairs "
                                            << se.pairs << " n " << q0.cols() << " " << to_string(se.status);
}

TEST_F(BsplineOptimizerTest, ZeroDeadlineTimesOut) {
  test::add_box(map_, {-0.3, -0.3, 0.0}, {0.3, 0.25, 2.5});
  const Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, 1.0}, {3.0, 0.0, 1.0}, problem_.knot_interval);
  BsplineOptimizer opt;
  const OptimizeSummary s = opt.optimize(q0, problem_, Termination::after(0.0));
  EXPECT_EQ(s.status, OptimizeStatus::Timeout);
  EXPECT_EQ(s.control_points.cols(), q0.cols());
  EXPECT_EQ(to_plan_status(s.status), PlanStatus::Timeout);
  std::atomic<bool> cancel{true};
  EXPECT_EQ(opt.optimize(q0, problem_, Termination::never(&cancel)).status, OptimizeStatus::Cancelled);
}

TEST_F(BsplineOptimizerTest, BadInputGivesAStatusNotAThrow) {
  Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, 1.0}, {3.0, 0.0, 1.0}, problem_.knot_interval);
  q0(1, 5) = std::nan("");
  BsplineOptimizer opt;
  OptimizeSummary s;
  EXPECT_NO_THROW(s = opt.optimize(q0, problem_, Termination::never()));
  EXPECT_EQ(s.status, OptimizeStatus::InvalidInput);
  EXPECT_FALSE(s.message.empty());
  q0(1, 5) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(opt.optimize(q0, problem_, Termination::never()).status, OptimizeStatus::InvalidInput);
  EXPECT_EQ(opt.optimize(Eigen::MatrixXd::Zero(3, 5), problem_, Termination::never()).status,
            OptimizeStatus::InvalidInput);
  OptimizeProblem nomap = problem_;
  nomap.map = nullptr;
  EXPECT_EQ(opt.optimize(line_control_points({0, 0, 1}, {3, 0, 1}, 0.24), nomap, Termination::never()).status,
            OptimizeStatus::InvalidInput);
  OptimizeProblem bad_ts = problem_;
  bad_ts.knot_interval = std::nan("");
  EXPECT_EQ(opt.optimize(line_control_points({0, 0, 1}, {3, 0, 1}, 0.24), bad_ts, Termination::never()).status,
            OptimizeStatus::InvalidInput);
  EXPECT_EQ(to_plan_status(OptimizeStatus::InvalidInput), PlanStatus::InvalidInput);
}

TEST_F(BsplineOptimizerTest, StartInsideAnObstacleIsInfeasible) {
  test::add_box(map_, {-3.3, -0.3, 0.0}, {-2.5, 0.3, 2.5});
  const Eigen::MatrixXd q0 = line_control_points({-3.0, 0.0, 1.0}, {3.0, 0.0, 1.0}, problem_.knot_interval);
  BsplineOptimizer opt;
  const OptimizeSummary s = opt.optimize(q0, problem_, Termination::never());
  EXPECT_EQ(s.status, OptimizeStatus::Infeasible) << s.message;
  EXPECT_EQ(to_plan_status(s.status), PlanStatus::OptimizerFailed);
}

TEST_F(BsplineOptimizerTest, ReusableAcrossCalls) {
  test::add_box(map_, {-0.3, -0.3, 0.0}, {0.3, 0.25, 2.5});
  BsplineOptimizer opt;
  const Eigen::MatrixXd a = line_control_points({-3.0, 0.0, 1.0}, {3.0, 0.0, 1.0}, problem_.knot_interval);
  const Eigen::MatrixXd b = line_control_points({0.0, -3.0, 1.0}, {0.0, 2.0, 1.0}, problem_.knot_interval);
  const OptimizeSummary s1 = opt.optimize(a, problem_, Termination::never());
  const OptimizeSummary s2 = opt.optimize(b, problem_, Termination::never());
  const OptimizeSummary s3 = opt.optimize(a, problem_, Termination::never());
  EXPECT_TRUE(succeeded(s1) && succeeded(s2) && succeeded(s3));
  EXPECT_EQ(colliding_samples(map_, s2), 0);
  // Deterministic: the same input gives the same output.
  EXPECT_EQ((s1.control_points - s3.control_points).cwiseAbs().maxCoeff(), 0.0);
}

TEST(BsplineOptimizer, ParamsValidateAndDefaults) {
  const OptimizerParams p;
  EXPECT_TRUE(p.validate());
  EXPECT_EQ(p.lambda_smooth, 1.0);
  EXPECT_EQ(p.lambda_collision, 0.5);
  EXPECT_EQ(p.lambda_feasibility, 0.1);
  EXPECT_EQ(p.lambda_fitness, 1.0);
  EXPECT_EQ(p.dist0, 0.5);
  EXPECT_EQ(p.lbfgs_memory, 16);
  EXPECT_EQ(p.max_iterations, 200);
  EXPECT_NEAR(p.knot_interval_for(2.0), 0.24, 1e-12);
  OptimizerParams bad;
  bad.dist0 = -1.0;
  EXPECT_FALSE(bad.validate());
  EXPECT_THROW(BsplineOptimizer{bad}, Error);
  EXPECT_EQ(to_string(OptimizeStatus::NumericalFailure), "NumericalFailure");
}

}  // namespace
}  // namespace henav::plan
