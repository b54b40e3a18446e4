#include "henav/plan/problem.hpp"

#include <cmath>
#include <string>

namespace henav::plan {
namespace {

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }
bool positive(double x) { return std::isfinite(x) && x > 0.0; }

}  // namespace

Status RobotLimits::validate() const {
  if (!positive(max_vel)) return Status::failure("RobotLimits.max_vel must be finite and > 0");
  if (!positive(max_acc)) return Status::failure("RobotLimits.max_acc must be finite and > 0");
  if (!positive(max_jerk)) return Status::failure("RobotLimits.max_jerk must be finite and > 0");
  return Status::ok();
}

Status PlanningProblem::validate() const {
  if (map == nullptr) return Status::failure("PlanningProblem.map is null");
  if (!finite(start.p)) return Status::failure("PlanningProblem.start.p is not finite");
  if (!finite(start.v)) return Status::failure("PlanningProblem.start.v is not finite");
  if (!finite(start.a)) return Status::failure("PlanningProblem.start.a is not finite");
  if (start.yaw && !std::isfinite(*start.yaw)) return Status::failure("PlanningProblem.start.yaw is not finite");
  if (!finite(goal.p)) return Status::failure("PlanningProblem.goal.p is not finite");
  if (!(std::isfinite(goal.tolerance) && goal.tolerance >= 0.0))
    return Status::failure("PlanningProblem.goal.tolerance must be finite and >= 0");
  if (Status s = limits.validate(); !s) return Status::failure("PlanningProblem.limits: " + s.message());
  if (Status s = body.validate(); !s) return Status::failure("PlanningProblem.body: " + s.message());
  const double res = map->resolution();
  if (!positive(res)) return Status::failure("PlanningProblem.map resolution must be finite and > 0");
  return Status::ok();
}

}  // namespace henav::plan
