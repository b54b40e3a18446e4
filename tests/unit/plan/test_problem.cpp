#include <atomic>
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "henav/plan/problem.hpp"
#include "henav/plan/status.hpp"
#include "henav/plan/termination.hpp"
#include "plan_test_util.hpp"

namespace henav::plan {
namespace {

PlanningProblem valid_problem(const map::OccupancyQuery& m) {
  PlanningProblem p;
  p.start.p = Eigen::Vector3d(0.0, 0.0, 0.1);
  p.goal.p = Eigen::Vector3d(3.0, 0.0, 0.1);
  p.map = &m;
  return p;
}

bool mentions(const Status& s, const std::string& what) { return s.message().find(what) != std::string::npos; }

TEST(PlanningProblem, DefaultsAreValidWithAMap) {
  test::GridMap m(Aabb{Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 1)});
  EXPECT_TRUE(valid_problem(m).validate().is_ok());
  EXPECT_DOUBLE_EQ(RobotLimits{}.max_vel, 2.0);
  EXPECT_DOUBLE_EQ(RobotLimits{}.max_acc, 3.0);
  EXPECT_DOUBLE_EQ(RobotLimits{}.max_jerk, 4.0);
}

TEST(PlanningProblem, NullMapIsInvalid) {
  test::GridMap m(Aabb{Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 1)});
  PlanningProblem p = valid_problem(m);
  p.map = nullptr;
  const Status s = p.validate();
  EXPECT_FALSE(s.is_ok());
  EXPECT_TRUE(mentions(s, "map")) << s.message();
}

TEST(PlanningProblem, NonFiniteFieldsAreNamed) {
  test::GridMap m(Aabb{Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 1)});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  {
    PlanningProblem p = valid_problem(m);
    p.start.p.x() = nan;
    EXPECT_TRUE(mentions(p.validate(), "start.p"));
  }
  {
    PlanningProblem p = valid_problem(m);
    p.start.v.y() = inf;
    EXPECT_TRUE(mentions(p.validate(), "start.v"));
  }
  {
    PlanningProblem p = valid_problem(m);
    p.start.a.z() = nan;
    EXPECT_TRUE(mentions(p.validate(), "start.a"));
  }
  {
    PlanningProblem p = valid_problem(m);
    p.start.yaw = nan;
    EXPECT_TRUE(mentions(p.validate(), "start.yaw"));
  }
  {
    PlanningProblem p = valid_problem(m);
    p.goal.p.z() = nan;
    EXPECT_TRUE(mentions(p.validate(), "goal.p"));
  }
  {
    PlanningProblem p = valid_problem(m);
    p.goal.tolerance = -1.0;
    EXPECT_TRUE(mentions(p.validate(), "goal.tolerance"));
  }
}

TEST(PlanningProblem, BadLimitsAndBodyAreInvalid) {
  test::GridMap m(Aabb{Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 1)});
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN()}) {
    PlanningProblem p = valid_problem(m);
    p.limits.max_vel = bad;
    EXPECT_TRUE(mentions(p.validate(), "max_vel"));
    p = valid_problem(m);
    p.limits.max_acc = bad;
    EXPECT_TRUE(mentions(p.validate(), "max_acc"));
    p = valid_problem(m);
    p.limits.max_jerk = bad;
    EXPECT_TRUE(mentions(p.validate(), "max_jerk"));
  }
  PlanningProblem p = valid_problem(m);
  p.body.box_size.x() = 0.0;
  EXPECT_TRUE(mentions(p.validate(), "body"));
}

// HE-Nav compared a grid index with the metre threshold (planner-spec §1); the judge is metric.
TEST(PlanningProblem, GroundJudgeIsMetricWithHysteresis) {
  const GroundJudge j{0.1, 0.1, 0.02};
  EXPECT_EQ(j.classify(0.1), Mode::Ground);
  EXPECT_EQ(j.classify(0.19), Mode::Ground);
  EXPECT_EQ(j.classify(0.21), Mode::Aerial);
  EXPECT_EQ(j.classify(1.5), Mode::Aerial);
  // Hysteresis: an aerial robot at 0.19 m stays aerial until below 0.18 m.
  EXPECT_EQ(j.classify(0.19, Mode::Aerial), Mode::Aerial);
  EXPECT_EQ(j.classify(0.17, Mode::Aerial), Mode::Ground);
  EXPECT_EQ(j.classify(0.19, Mode::Ground), Mode::Ground);
  EXPECT_EQ(j.classify(0.21, Mode::Ground), Mode::Aerial);
}

TEST(PlanningProblem, StatusAndModeNames) {
  EXPECT_EQ(to_string(PlanStatus::Success), "Success");
  EXPECT_EQ(to_string(PlanStatus::ApproximateSuccess), "ApproximateSuccess");
  EXPECT_EQ(to_string(PlanStatus::Timeout), "Timeout");
  EXPECT_EQ(to_string(PlanStatus::StartInCollision), "StartInCollision");
  EXPECT_EQ(to_string(PlanStatus::GoalInCollision), "GoalInCollision");
  EXPECT_EQ(to_string(PlanStatus::GoalUnreachable), "GoalUnreachable");
  EXPECT_EQ(to_string(PlanStatus::PoolExhausted), "PoolExhausted");
  EXPECT_EQ(to_string(PlanStatus::OptimizerFailed), "OptimizerFailed");
  EXPECT_EQ(to_string(PlanStatus::InvalidInput), "InvalidInput");
  EXPECT_EQ(to_string(PlanStatus::Cancelled), "Cancelled");
  EXPECT_EQ(to_string(Mode::Ground), "Ground");
  EXPECT_EQ(to_string(Mode::Aerial), "Aerial");
  EXPECT_TRUE(has_path(PlanStatus::Success));
  EXPECT_TRUE(has_path(PlanStatus::ApproximateSuccess));
  EXPECT_FALSE(has_path(PlanStatus::Timeout));
}

TEST(Termination, NeverDoesNotExpire) {
  const Termination t = Termination::never();
  EXPECT_FALSE(t.expired());
  EXPECT_FALSE(t.has_deadline());
}

TEST(Termination, ZeroDeadlineIsExpiredAtOnce) {
  EXPECT_TRUE(Termination::after(0.0).expired());
  EXPECT_TRUE(Termination::after(-5.0).timed_out());
  EXPECT_FALSE(Termination::after(0.0).cancelled());
}

TEST(Termination, CancelFlagIsPolled) {
  std::atomic<bool> cancel{false};
  const Termination t = Termination::never(&cancel);
  EXPECT_FALSE(t.expired());
  cancel = true;
  EXPECT_TRUE(t.expired());
  EXPECT_TRUE(t.cancelled());
  EXPECT_FALSE(t.timed_out());
}

TEST(Termination, TightenedKeepsTheEarlierDeadlineAndTheFlag) {
  std::atomic<bool> cancel{false};
  const Termination past = Termination::after(0.0, &cancel);
  EXPECT_TRUE(past.tightened(1e9).expired());  // the earlier (past) deadline wins
  EXPECT_EQ(past.tightened(1e9).cancel_flag(), &cancel);
  const Termination open = Termination::never();
  EXPECT_TRUE(open.tightened(1e6).has_deadline());
  EXPECT_FALSE(open.tightened(0.0).has_deadline());  // 0 = no extra limit
}

}  // namespace
}  // namespace henav::plan
