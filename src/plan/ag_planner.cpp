#include "henav/plan/ag_planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <sstream>
#include <utility>
#include <vector>

#include "henav/core/error.hpp"
#include "path_fit.hpp"
#include "henav/plan/detail/body_clearance.hpp"

namespace henav::plan {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

using detail::hold_floor;
using Fit = detail::PathFit;

// Control point i takes the mode of sample i - 1; at least min_samples samples (EGO: 7).
Fit fit_path(const SearchResult& r, double ts_max, int min_samples, double ground_z) {
  return detail::fit_front_end_path(r, ts_max, std::max(1, min_samples - 1), ground_z, detail::SnapGround::EndOnly);
}

// The fallback re-fits the front-end path at ts' / div, div = 1..kMaxFitDivisions: denser knots
// hug the (collision-free) path more closely in tight places.
constexpr int kMaxFitDivisions = 6;

// The front-end path's samples at their headings (the any-yaw box where the check has no
// yaw_half_extents).
bool path_collision_free(const SearchResult& r, detail::BodyClearance& c, double dt) {
  for (const PathSample& s : r.sample(dt))
    if (!c.free_at_yaw(s.p, s.yaw)) return false;
  return true;
}

// Whole-trajectory body check in the configuration space of the body grown by a margin m, at
// the trajectory's yaw (the any-yaw box first; the box at that yaw where the check has
// yaw_half_extents), with samples at most 2 m apart along the curve (per knot span, from the
// convex hull bound on the speed), so the true body is clear everywhere between samples.
// Returns the first colliding time from the start, or < 0.
double first_body_collision(const Trajectory& tr, detail::BodyClearance& c, double spacing, Eigen::Vector3d* where) {
  const UniformBspline& sp = tr.spline();
  const auto fits = [&](double t, const Eigen::Vector3d& p) {
    return c.free(p) || c.free_turned(p, tr.sample(tr.start_time() + t).yaw, c.config().outside_is_blocked);
  };
  const Eigen::MatrixXd& q = sp.control_points();
  const double ts = sp.knot_interval();
  const Eigen::Index spans = q.cols() - 3;
  for (Eigen::Index k = 0; k < spans; ++k) {
    double vmax = 0.0;
    for (int i = 0; i < 3; ++i) vmax = std::max(vmax, (q.col(k + i + 1) - q.col(k + i)).norm() / ts);
    const int n = std::max(1, static_cast<int>(std::ceil(vmax * ts / spacing)));
    for (int j = 0; j < n; ++j) {
      const double t = (static_cast<double>(k) + static_cast<double>(j) / n) * ts;
      const Eigen::Vector3d p = sp.evaluate(t);
      if (!fits(t, p)) {
        *where = p;
        return t;
      }
    }
  }
  const Eigen::Vector3d p = sp.evaluate(sp.duration());
  if (!fits(sp.duration(), p)) {
    *where = p;
    return sp.duration();
  }
  return -1.0;
}

}  // namespace

Status AgPlannerParams::validate() const {
  if (Status s = front_end.validate(); !s) return Status::failure("AgPlannerParams.front_end: " + s.message());
  if (Status s = optimizer.validate(); !s) return Status::failure("AgPlannerParams.optimizer: " + s.message());
  if (!(std::isfinite(ground_judge.threshold) && ground_judge.threshold > 0.0))
    return Status::failure("AgPlannerParams.ground_judge.threshold must be finite and > 0");
  if (!(std::isfinite(ground_judge.hysteresis) && ground_judge.hysteresis >= 0.0 &&
        ground_judge.hysteresis < ground_judge.threshold))
    return Status::failure("AgPlannerParams.ground_judge.hysteresis must be in [0, threshold)");
  if (min_samples < 2) return Status::failure("AgPlannerParams.min_samples must be >= 2");
  if (!(std::isfinite(collision_check_dt) && collision_check_dt >= 0.0))
    return Status::failure("AgPlannerParams.collision_check_dt must be finite and >= 0");
  if (!(yaw.stopped_speed >= 0.0 && yaw.look_ahead_s >= 0.0 && yaw.min_look_ahead_m >= 0.0 &&
        yaw.max_aerial_yaw_rate > 0.0 && std::isfinite(yaw.max_aerial_yaw_rate)))
    return Status::failure("AgPlannerParams.yaw: speeds and distances must be >= 0, the rate > 0");
  return Status::ok();
}

struct AgPlanner::Impl {
  explicit Impl(const AgPlannerParams& p) : params(p), front(p.front_end), opt(p.optimizer) {}
  AgPlannerParams params;
  HybridAStar front;
  std::unique_ptr<HybridAStar> any_yaw_front;  // front_end without heading_aware_body, made on first use
  HybridAStar& any_yaw() {
    if (!any_yaw_front) {
      HybridAStarParams p = params.front_end;
      p.heading_aware_body = false;
      any_yaw_front = std::make_unique<HybridAStar>(p);
    }
    return *any_yaw_front;
  }
  BsplineOptimizer opt;
  detail::BodyClearance check;   // final checks (outside the window = blocked? no: as the map)
  detail::BodyClearance cspace;  // the back end's configuration space
  detail::BodySpaceMap cspace_map{&cspace};
};

namespace {
const AgPlannerParams& checked(const AgPlannerParams& p) {
  if (Status s = p.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message());
  return p;
}
}  // namespace

AgPlanner::AgPlanner(const AgPlannerParams& params) : impl_(std::make_unique<Impl>(checked(params))) {}
AgPlanner::~AgPlanner() = default;
AgPlanner::AgPlanner(AgPlanner&&) noexcept = default;
AgPlanner& AgPlanner::operator=(AgPlanner&&) noexcept = default;

const AgPlannerParams& AgPlanner::params() const { return impl_->params; }

// A path that only the body's heading admits (HybridAStarParams::heading_aware_body) can fail
// the final checks, which are made at the trajectory's own yaw (in the air it lags the
// heading): then the front end runs again at any yaw, as it did before headings were used.
PlanResult AgPlanner::plan(const PlanningProblem& problem, const Termination& termination, double start_time) {
  PlanResult r = plan_with(impl_->front, problem, termination, start_time);
  if (r.status != PlanStatus::OptimizerFailed || !impl_->params.front_end.heading_aware_body || termination.expired())
    return r;
  PlanResult again = plan_with(impl_->any_yaw(), problem, termination, start_time);
  // Either answer reports the time of both passes.
  auto add_timings = [](PlanTimings& to, const PlanTimings& from) {
    to.front_end_ms += from.front_end_ms;
    to.optimize_ms += from.optimize_ms;
    to.refine_ms += from.refine_ms;
    to.total_ms += from.total_ms;
  };
  if (!has_path(again.status)) {
    add_timings(r.timings, again.timings);
    return r;
  }
  add_timings(again.timings, r.timings);
  again.message += " (front end at any yaw: the heading's path " + r.message + ")";
  return again;
}

PlanResult AgPlanner::plan_with(HybridAStar& front, const PlanningProblem& problem, const Termination& termination,
                                double start_time) {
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
  const AgPlannerParams& P = impl_->params;
  const double ground_z = P.front_end.floor_height + problem.body.half_height();
  const GroundJudge judge{ground_z, P.ground_judge.threshold, P.ground_judge.hysteresis};
  const map::OccupancyQuery& m = *problem.map;
  const double res = m.resolution() > 0.0 ? m.resolution() : 0.1;
  // The body grown by the front end's margin (absorbs the sampling and the map's cell rounding),
  // at any yaw: the front end's configuration space, so a path it found passes this check.
  // Final checks: the body grown by half the front end's margin, samples at most that margin
  // apart, so the true body is clear between samples, and a path the front end checked (body +
  // its margin, samples <= margin apart) passes this check too.
  const double check_margin = 0.5 * P.front_end.body_margin;
  double check_spacing = check_margin > 0.0 ? 2.0 * check_margin : 0.25 * res;
  if (P.collision_check_dt > 0.0)  // a caller's explicit step, as a distance at max_vel
    check_spacing = std::min(check_spacing, P.collision_check_dt * problem.limits.max_vel);
  detail::BodyClearanceConfig cc;
  cc.reach = detail::body_reach(problem.body, check_margin);
  cc.ground_z = ground_z - 1e-6;
  cc.floor_height = P.front_end.floor_height;
  cc.inflation_cells = P.front_end.map_inflation_cells;
  cc.unknown_is_occupied = false;
  cc.outside_is_blocked = false;
  cc.predictions = P.front_end.predictions;
  if (P.front_end.heading_aware_body) cc.yaw_half_extents = detail::body_half_extents(problem.body, check_margin);
  impl_->check.reset(m, cc);
  const std::optional<double> yaw0 = problem.start.yaw;

  try {
    // 1. Front end.
    const auto t_fe = Clock::now();
    const SearchResult path = front.search(problem, termination);
    out.timings.front_end_ms = ms_since(t_fe);
    out.search = path.stats;
    if (!has_path(path.status)) return finish(path.status, "front end: " + path.message);
    out.front_end_reached_goal = path.status == PlanStatus::Success;
    const PlanStatus fe_status = path.status;
    const double T = path.duration();
    if (path.segments.empty() || !(T > 1e-6)) {
      Eigen::Vector3d p = problem.start.p;
      if (problem.start.mode == Mode::Ground) p.z() = ground_z;
      out.trajectory = Trajectory::stop_at(p, problem.start.mode, start_time, yaw0.value_or(0.0));
      return finish(fe_status, "start within the goal tolerance: hold the start");
    }

    // 2-3. Initial control points and modes.
    const double ts = P.optimizer.knot_interval_for(problem.limits.max_vel);
    const Fit fit = fit_path(path, ts, P.min_samples, ground_z);
    auto make_traj = [&](Eigen::MatrixXd q, double dt, std::vector<Mode> modes) {
      hold_floor(q, modes, ground_z);
      return Trajectory(UniformBspline(q, dt), std::move(modes), start_time, judge, yaw0, P.yaw);
    };
    auto usable = [&](const Trajectory& tr, std::string* why) {
      const FeasibilityReport f =
          tr.check_feasibility(problem.limits, P.optimizer.feasibility_tolerance, P.optimizer.velocity_check);
      if (!f.feasible) {
        std::ostringstream s;
        s << "exceeds the limits (max |v| " << f.max_vel << ", max |a| " << f.max_acc << ")";
        *why = s.str();
        return false;
      }
      Eigen::Vector3d where;
      const double tc = first_body_collision(tr, impl_->check, check_spacing, &where);
      if (tc >= 0.0) {
        std::ostringstream s;
        s << "collides at t = " << tc << " s, p = " << where.transpose();
        *why = s.str();
        return false;
      }
      return true;
    };

    // 4-5. Rebound optimisation + refinement, whole-trajectory check.
    std::string opt_problem;
    PlanStatus fail_status = PlanStatus::OptimizerFailed;
    if (P.optimize) {
      OptimizeProblem op;
      op.map = &m;
      if (P.body_aware_optimizer) {  // the back end sees the body's configuration space
        detail::BodyClearance& fe = front.clearance();
        if (P.optimizer_body_margin < 0.0 && fe.map() == &m) {
          impl_->cspace_map.bind(&fe);  // the front end's C-space: reuse its cached answers
        } else {
          detail::BodyClearanceConfig oc = cc;
          oc.reach = detail::body_reach(problem.body, P.optimizer_body_margin < 0.0 ? P.front_end.body_margin
                                                                                     : P.optimizer_body_margin);
          oc.unknown_is_occupied = P.front_end.unknown_is_occupied;
          impl_->cspace.reset(m, oc);
          impl_->cspace_map.bind(&impl_->cspace);
        }
        op.map = &impl_->cspace_map;
      }
      op.knot_interval = fit.ts;
      op.limits = problem.limits;
      op.modes = fit.modes;
      op.ground_judge = judge;
      out.optimize = impl_->opt.optimize(fit.q, op, termination);
      out.timings.optimize_ms = out.optimize.rebound_ms;
      out.timings.refine_ms = out.optimize.refine_ms;
      const OptimizeStatus os = out.optimize.status;
      if (os == OptimizeStatus::Converged || os == OptimizeStatus::MaxIterations) {
        Trajectory tr = make_traj(out.optimize.control_points, out.optimize.knot_interval, out.optimize.modes);
        std::string why;
        if (usable(tr, &why)) {
          out.trajectory = std::move(tr);
          return finish(fe_status, fe_status == PlanStatus::Success ? "optimised" : "optimised (front end: " + path.message + ")");
        }
        opt_problem = "optimised trajectory " + why;
      } else {
        opt_problem = "optimiser " + std::string(to_string(os)) + ": " + out.optimize.message;
        fail_status = to_plan_status(os);
        if (fail_status == PlanStatus::Success) fail_status = PlanStatus::OptimizerFailed;
      }
    } else {
      opt_problem = "optimisation disabled";
    }

    // 6. Fallback: the fit of the front-end path when that path is collision-free.
    if (P.fallback_to_front_end || !P.optimize) {
      if (path_collision_free(path, impl_->check, check_spacing / (std::sqrt(3.0) * problem.limits.max_vel))) {
        std::string why;
        for (int div = 1; div <= kMaxFitDivisions; ++div) {
          const Fit f = div == 1 ? fit : fit_path(path, ts / div, P.min_samples, ground_z);
          // The path's bang-bang accelerations make the fit overshoot a little: EGO's time
          // re-allocation (same control point count) until within limits, ground z held.
          UniformBspline sp(f.q, f.ts);
          for (int round = 0; round < 3; ++round) {
            const FeasibilityReport fr =
                sp.check_feasibility(problem.limits.max_vel, problem.limits.max_acc,
                                     P.optimizer.feasibility_tolerance, P.optimizer.velocity_check);
            if (fr.feasible) break;
            UniformBspline re = sp.reallocate_time(fr.ratio * 1.02, f.bd);
            if (re.num_control_points() != static_cast<int>(f.modes.size())) break;
            Eigen::MatrixXd q = re.control_points();
            hold_floor(q, f.modes, ground_z);
            sp = UniformBspline(q, re.knot_interval());
          }
          // Still over the limits (EGO's re-allocation keeps the first and last knots, where the
          // path's bang-bang start/stop lives): slow the whole fit down uniformly. Same control
          // points, so the same collision-free curve; v scales by 1/k and a by 1/k^2, the start
          // velocity too, so only from (near) rest, where that changes nothing.
          if (problem.start.v.norm() <= P.front_end.stopped_speed) {
            const FeasibilityReport fr =
                sp.check_feasibility(problem.limits.max_vel, problem.limits.max_acc,
                                     P.optimizer.feasibility_tolerance, P.optimizer.velocity_check);
            if (!fr.feasible && std::isfinite(fr.ratio) && fr.ratio < 4.0)
              sp = UniformBspline(sp.control_points(), sp.knot_interval() * fr.ratio * 1.01);
          }
          Trajectory tr = make_traj(sp.control_points(), sp.knot_interval(), f.modes);
          if (usable(tr, &why)) {
            out.trajectory = std::move(tr);
            out.used_fallback = P.optimize;
            return finish(fe_status, opt_problem + "; using the B-spline fitted to the front-end path");
          }
        }
        opt_problem += "; the front-end fit " + why;
      } else {
        opt_problem += "; the front-end path itself collides";
      }
    }
    if (!P.optimize) fail_status = PlanStatus::OptimizerFailed;
    return finish(fail_status, opt_problem);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    return finish(PlanStatus::OptimizerFailed, std::string("internal error: ") + e.what());
  }
}

}  // namespace henav::plan
