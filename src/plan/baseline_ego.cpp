// "ego": EGO-Planner behaviour on the AGR (include/henav/plan/baselines.hpp, docs/baselines.md):
// straight initial path ignoring obstacles (take-off, cruise at flight height, descent), uniform
// cubic B-spline, EGO's rebound optimisation (BsplineOptimizer), every control point Aerial.
#include <algorithm>
#include <cmath>
#include <exception>
#include <sstream>
#include <vector>

#include "baseline_common.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/baselines.hpp"
#include "henav/plan/guide_astar.hpp"

namespace henav::plan {
namespace {

using namespace baseline_detail;

class EgoPlanner final : public LocalPlanner {
 public:
  explicit EgoPlanner(const EgoPlannerParams& p) : P_(p), opt_(optimizer_params(p)), astar_(astar_params(p)) {}
  std::string_view name() const override { return "ego"; }
  PlanResult plan(const PlanningProblem& problem, const Termination& termination, double start_time) override;

 private:
  static OptimizerParams optimizer_params(const EgoPlannerParams& p) {
    OptimizerParams o = p.optimizer;
    o.check_whole_trajectory = !p.check_first_two_thirds;
    return o;
  }
  static GuideAStarParams astar_params(const EgoPlannerParams& p) {
    GuideAStarParams a = p.optimizer.astar;
    a.aerial_penalty = 0.0;  // initial-path A*: no ground preference
    return a;
  }
  EgoPlannerParams P_;
  BsplineOptimizer opt_;
  GuideAStar astar_;
};

// EGO's initial path: a straight take-off leg to flight height, cruise, a straight descent leg to
// the goal's height (or the goal raised to flight height). Short distances: a lower apex.
std::vector<Eigen::Vector3d> straight_path(const Eigen::Vector3d& s, const Eigen::Vector3d& g, double flight_z,
                                           double slope) {
  std::vector<Eigen::Vector3d> p{s};
  Eigen::Vector2d d = (g - s).head<2>();
  const double L = d.norm();
  const Eigen::Vector2d u = L > 1e-9 ? Eigen::Vector2d(d / L) : Eigen::Vector2d::Zero();
  const double up = std::max(0.0, flight_z - s.z()) / slope, down = std::max(0.0, flight_z - g.z()) / slope;
  if (L < 1e-9) {
    p.push_back(g);
    return p;
  }
  if (up + down <= L) {
    const Eigen::Vector2d a = s.head<2>() + u * up, b = g.head<2>() - u * down;
    if (up > 1e-6) p.emplace_back(a.x(), a.y(), flight_z);
    if ((b - a).norm() > 1e-6 || up <= 1e-6) p.emplace_back(b.x(), b.y(), flight_z);
  } else {
    // Apex where the two legs meet.
    const double zs = s.z(), zg = g.z();
    const double x = std::clamp((L * slope + zg - zs) / (2.0 * slope), 0.0, L);
    const double za = zs + slope * x;
    const Eigen::Vector2d a = s.head<2>() + u * x;
    if (za > std::max(zs, zg) + 1e-6) p.emplace_back(a.x(), a.y(), za);
  }
  if ((p.back() - g).norm() > 1e-9) p.push_back(g);
  return p;
}

PlanResult EgoPlanner::plan(const PlanningProblem& problem, const Termination& termination, double start_time) {
  const auto t_start = Clock::now();
  PlanResult out;
  auto finish = [&](PlanStatus st, std::string msg) -> PlanResult {
    out.status = st;
    out.message = std::move(msg);
    out.timings.total_ms = ms_since(t_start);
    return std::move(out);
  };
  if (Status s = problem.validate(); !s) return finish(PlanStatus::InvalidInput, s.message());
  if (!std::isfinite(start_time)) return finish(PlanStatus::InvalidInput, "start_time is not finite");
  if (termination.cancelled()) return finish(PlanStatus::Cancelled, "cancelled before planning");
  if (termination.timed_out()) return finish(PlanStatus::Timeout, "deadline passed before planning");
  try {
    const map::OccupancyQuery& m = *problem.map;
    const double ground_z = P_.floor_height + problem.body.half_height();
    const GroundJudge judge{ground_z, 0.1, 0.02};
    const int K = P_.body.map_inflation_cells;
    const RobotBody check_body = grown_body(problem.body, P_.body.body_margin);
    const double res = m.resolution() > 0.0 ? m.resolution() : 0.1;
    const double check_dt = P_.body.collision_check_dt > 0.0 ? P_.body.collision_check_dt : 0.25 * res / problem.limits.max_vel;
    const double fraction = P_.check_first_two_thirds ? 2.0 / 3.0 : 1.0;
    const double yaw0 = problem.start.yaw.value_or(0.0);
    Eigen::Vector3d start = problem.start.p;
    if (problem.start.mode == Mode::Ground) start.z() = std::max(start.z(), ground_z);
    if (body_collides(m, check_body, start, yaw0, K)) return finish(PlanStatus::StartInCollision, "the body at the start overlaps the map");
    Eigen::Vector3d goal = problem.goal.p;
    const Mode goal_mode = problem.goal.mode ? *problem.goal.mode : judge.classify(goal.z());
    if (goal_mode == Mode::Ground) goal.z() = ground_z;
    if (!P_.descend_to_goal) goal.z() = P_.flight_height;
    goal.z() = std::max(goal.z(), ground_z);
    CspaceMap cs(m, problem.body, P_.body.body_margin, K);
    if (m.bounds().contains(goal) && cs.is_occupied_inflated(goal))
      return finish(PlanStatus::GoalInCollision, "the body at the goal overlaps the map");
    if ((goal - start).norm() < 0.2) {  // EGO: no replan closer than 0.2 m; hold
      out.trajectory = Trajectory::stop_at(start, Mode::Aerial, start_time, yaw0);
      return finish(PlanStatus::Success, "start within 0.2 m of the goal: hold the start");
    }
    cs.set_relax(start, P_.start_relax_radius, yaw0);
    const map::OccupancyQuery& opt_map = P_.configuration_space ? static_cast<const map::OccupancyQuery&>(cs) : m;

    const double ts = P_.optimizer.knot_interval_for(problem.limits.max_vel);
    auto attempt = [&](const std::vector<Eigen::Vector3d>& poly, const char* label, std::string* why) -> bool {
      const auto t_init = Clock::now();
      const PolylineFit f = fit_polyline(poly, problem.start.v, problem.start.a, problem.limits.max_vel,
                                         problem.limits.max_acc, ts, P_.min_samples);
      const std::vector<Mode> modes(static_cast<std::size_t>(f.q.cols()), Mode::Aerial);
      Eigen::MatrixXd q0 = f.q;
      hold_floor(q0, modes, ground_z);
      out.timings.front_end_ms += ms_since(t_init);
      OptimizeProblem op;
      op.map = &opt_map;
      op.knot_interval = f.ts;
      op.limits = problem.limits;
      op.modes = modes;
      op.ground_judge = judge;
      out.optimize = opt_.optimize(q0, op, termination);
      out.timings.optimize_ms += out.optimize.rebound_ms;
      out.timings.refine_ms += out.optimize.refine_ms;
      const OptimizeStatus os = out.optimize.status;
      if (os != OptimizeStatus::Converged && os != OptimizeStatus::MaxIterations) {
        *why = std::string(label) + ": optimiser " + std::string(to_string(os)) + ": " + out.optimize.message;
        return false;
      }
      Eigen::MatrixXd q = out.optimize.control_points;
      std::vector<Mode> am(static_cast<std::size_t>(q.cols()), Mode::Aerial);
      hold_floor(q, am, ground_z);
      Trajectory tr(UniformBspline(q, out.optimize.knot_interval), am, start_time, judge, problem.start.yaw, P_.yaw);
      std::string w;
      if (!trajectory_usable(tr, m, check_body, problem.limits, P_.optimizer.feasibility_tolerance, check_dt, K, fraction, &w)) {
        *why = std::string(label) + ": optimised trajectory " + w;
        return false;
      }
      out.trajectory = std::move(tr);
      return true;
    };

    std::string why;
    const std::vector<Eigen::Vector3d> line = straight_path(start, goal, std::max(P_.flight_height, ground_z), P_.climb_slope);
    if (attempt(line, "straight initial path", &why)) return finish(PlanStatus::Success, "optimised (straight initial path)");
    if (termination.expired())
      return finish(termination.cancelled() ? PlanStatus::Cancelled : PlanStatus::Timeout, why);
    if (P_.astar_initial_path_fallback) {
      const auto t_a = Clock::now();
      const GuideAStarResult& r = astar_.search(start, goal, cs, termination);
      out.timings.front_end_ms += ms_since(t_a);
      out.search.expansions = r.expansions;
      if (r.status == GuideAStarStatus::Found && r.path.size() >= 2) {
        std::vector<Eigen::Vector3d> path = r.path;
        path.front() = start;
        if ((path.back() - goal).norm() > 1e-9) path.push_back(goal);
        path = shortcut_path(path, 0.5 * res, [&](const Eigen::Vector3d& p) { return cs.is_occupied_inflated(p); },
                             [](const Eigen::Vector3d&) { return 0; });
        std::string why2;
        if (attempt(path, "A* initial path", &why2)) return finish(PlanStatus::Success, why + "; optimised (A* initial path)");
        why += "; " + why2;
        // Last resort (ours, as AgPlanner's fallback): the A* path itself, densely fitted and
        // time-parameterised, every control point still Aerial.
        double cruise = 1.0, ts_fb = std::min(ts, 0.15 / problem.limits.max_vel);
        for (int k = 0; k < 4 && !termination.expired(); ++k) {
          const PolylineFit f = fit_polyline(path, problem.start.v, problem.start.a, cruise * problem.limits.max_vel,
                                             0.5 * problem.limits.max_acc, ts_fb, P_.min_samples);
          Eigen::MatrixXd q = f.q;
          const std::vector<Mode> am(static_cast<std::size_t>(q.cols()), Mode::Aerial);
          hold_floor(q, am, ground_z);
          const UniformBspline sp = reallocate_until_feasible(UniformBspline(q, f.ts), f.bd, problem.limits,
                                                              P_.optimizer.feasibility_tolerance, 3, am, ground_z);
          Trajectory tr(sp, am, start_time, judge, problem.start.yaw, P_.yaw);
          std::string w;
          if (trajectory_usable(tr, m, check_body, problem.limits, P_.optimizer.feasibility_tolerance, check_dt, K, fraction,
                                &w)) {
            out.trajectory = std::move(tr);
            out.used_fallback = true;
            return finish(PlanStatus::Success, why + "; using the B-spline fitted to the A* initial path");
          }
          why2 = w;
          ts_fb /= 1.5;
          cruise *= 0.75;
        }
        why += "; A* path fit " + why2;
      } else {
        why += "; initial-path A* " + std::string(to_string(r.status));
      }
    }
    if (termination.expired())
      return finish(termination.cancelled() ? PlanStatus::Cancelled : PlanStatus::Timeout, why);
    const OptimizeStatus os = out.optimize.status;
    PlanStatus st = to_plan_status(os);
    if (st == PlanStatus::Success || st == PlanStatus::InvalidInput) st = PlanStatus::OptimizerFailed;
    return finish(st, why);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    return finish(PlanStatus::OptimizerFailed, std::string("internal error: ") + e.what());
  }
}

}  // namespace

std::unique_ptr<LocalPlanner> make_ego_planner(const EgoPlannerParams& params) {
  if (Status s = params.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message());
  return std::make_unique<EgoPlanner>(params);
}

}  // namespace henav::plan
