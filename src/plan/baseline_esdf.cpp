// "esdf": an ESDF-based AGR planner like TABV / AGRNav (include/henav/plan/baselines.hpp,
// docs/baselines.md): kinodynamic hybrid A* with TABV's non-accumulating aerial penalty, a
// B-spline through its samples optimised by NLopt LD_LBFGS on smoothness + ESDF distance +
// squared feasibility (+ endpoint, + ground curvature), over a map::Esdf rebuilt lazily after
// notify_map_updated(). Ground control points keep z at the ground height (TABV boxes it to
// +-1 cm); other variables are boxed to +-variable_box around their initial value (TABV).
#include <algorithm>
#include <cmath>
#include <exception>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <nlopt.hpp>

#include "baseline_common.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/baselines.hpp"
#include "henav/plan/costs/curvature.hpp"
#include "henav/plan/costs/smoothness.hpp"

namespace henav::plan {
namespace {

using namespace baseline_detail;

using SampledFit = detail::PathFit;

// FP getSamples / TABV getHybridSamples: n = max(min_segments, ceil(T / ts)) equal steps, ground
// samples on the floor, control point i takes the mode of sample i - 1.
SampledFit fit_search(const SearchResult& r, double ts_max, int min_segments, double ground_z) {
  return detail::fit_front_end_path(r, ts_max, min_segments, ground_z, detail::SnapGround::EverySample);
}

class EsdfPlanner final : public LocalPlanner {
 public:
  explicit EsdfPlanner(const EsdfPlannerParams& p)
      : P_(p), front_(p.front_end), esdf_(p.esdf), smooth_(p.lambda_smooth), dist_(p.lambda_distance, p.dist0),
        feas_(p.lambda_feasibility), end_(p.lambda_endpoint), curv_(p.lambda_curvature, p.kappa_max) {}
  std::string_view name() const override { return "esdf"; }
  void notify_map_updated() override { stale_ = true; }
  PlanResult plan(const PlanningProblem& problem, const Termination& termination, double start_time) override;

 private:
  struct Opt {
    EsdfPlanner* self;
    Eigen::MatrixXd q, grad;
    std::vector<std::pair<int, int>> vars;  // (column, axis)
    bool use_endpoint = false;
    double best = 1e300;
    std::vector<double> best_x;
    int evaluations = 0;
    const Termination* term = nullptr;
  };
  static double objective(const std::vector<double>& x, std::vector<double>& g, void* data);
  double evaluate(Opt& o);
  // Returns true when the ESDF was rebuilt (time in *ms).
  Status prepare_esdf(const PlanningProblem& problem, double* ms);

  EsdfPlannerParams P_;
  HybridAStar front_;
  map::Esdf esdf_;
  SmoothnessCost smooth_;
  EsdfDistanceCost dist_;
  SquaredFeasibilityCost feas_;
  EndpointCost end_;
  CurvatureCost curv_;
  CostContext ctx_;
  bool stale_ = true;
  const map::OccupancyQuery* esdf_map_ = nullptr;
  Aabb esdf_region_;
};

Status EsdfPlanner::prepare_esdf(const PlanningProblem& problem, double* ms) {
  *ms = 0.0;
  const map::OccupancyQuery& m = *problem.map;
  Aabb region = m.bounds();
  if (P_.esdf_region_margin > 0.0) {
    const Eigen::Vector3d lo = problem.start.p.cwiseMin(problem.goal.p).array() - P_.esdf_region_margin;
    const Eigen::Vector3d hi = problem.start.p.cwiseMax(problem.goal.p).array() + P_.esdf_region_margin;
    region.min.head<2>() = region.min.head<2>().cwiseMax(lo.head<2>());
    region.max.head<2>() = region.max.head<2>().cwiseMin(hi.head<2>());
  }
  region.min.z() = std::max(region.min.z(), P_.esdf_floor);
  // One layer above the ceiling: the virtual ceiling (Occupied above it) is an obstacle of the
  // field, as TABV's ceiling layer, so aerial points are pushed down from it. The floor is not.
  region.max.z() = std::min(region.max.z(), P_.esdf_ceiling + m.resolution());
  const bool same_region = esdf_region_.min.isApprox(region.min, 1e-9) && esdf_region_.max.isApprox(region.max, 1e-9);
  if (!stale_ && esdf_map_ == &m && same_region && !esdf_.empty()) return Status::ok();
  const auto t0 = Clock::now();
  Status s = esdf_.build(m, region);
  *ms = ms_since(t0);
  if (!s) {
    esdf_map_ = nullptr;
    return s;
  }
  stale_ = false;
  esdf_map_ = &m;
  esdf_region_ = region;
  return Status::ok();
}

double EsdfPlanner::evaluate(Opt& o) {
  o.grad.setZero();
  double J = smooth_.evaluate(o.q, o.grad);
  J += dist_.evaluate(o.q, o.grad);
  J += feas_.evaluate(o.q, o.grad);
  if (o.use_endpoint) J += end_.evaluate(o.q, o.grad);
  if (P_.lambda_curvature > 0.0) J += curv_.evaluate(o.q, o.grad);
  return J;
}

double EsdfPlanner::objective(const std::vector<double>& x, std::vector<double>& g, void* data) {
  Opt& o = *static_cast<Opt*>(data);
  for (std::size_t v = 0; v < o.vars.size(); ++v) o.q(o.vars[v].second, o.vars[v].first) = x[v];
  const double J = o.self->evaluate(o);
  ++o.evaluations;
  if (!g.empty())
    for (std::size_t v = 0; v < o.vars.size(); ++v) g[v] = o.grad(o.vars[v].second, o.vars[v].first);
  if (std::isfinite(J) && J < o.best) {
    o.best = J;
    o.best_x = x;
  }
  if (o.term != nullptr && o.term->expired()) throw nlopt::forced_stop();
  return J;
}

PlanResult EsdfPlanner::plan(const PlanningProblem& problem, const Termination& termination, double start_time) {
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
  try {
    const map::OccupancyQuery& m = *problem.map;
    const double ground_z = P_.front_end.floor_height + problem.body.half_height();
    const GroundJudge judge{ground_z, P_.ground_judge.threshold, P_.ground_judge.hysteresis};
    const int K = P_.body.map_inflation_cells;
    const RobotBody check_body = grown_body(problem.body, P_.body.body_margin);
    const double res = m.resolution() > 0.0 ? m.resolution() : 0.1;
    const double check_dt = P_.body.collision_check_dt > 0.0 ? P_.body.collision_check_dt : 0.25 * res / problem.limits.max_vel;
    const std::optional<double> yaw0 = problem.start.yaw;

    // 1. Front end (TABV penalty).
    const auto t_fe = Clock::now();
    const SearchResult path = front_.search(problem, termination);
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

    // 2. The ESDF the optimiser needs (rebuilt after a map update).
    double prep_ms = 0.0;
    if (Status s = prepare_esdf(problem, &prep_ms); !s) {
      out.timings.map_prep_ms = prep_ms;
      return finish(PlanStatus::InvalidInput, "ESDF: " + s.message());
    }
    out.timings.map_prep_ms = prep_ms;

    // 3. Initial control points.
    const double ts = P_.control_point_distance / problem.limits.max_vel;
    const SampledFit fit = fit_search(path, ts, P_.min_segments, ground_z);
    auto make_traj = [&](Eigen::MatrixXd q, double dt, const std::vector<Mode>& modes) {
      hold_floor(q, modes, ground_z);
      return Trajectory(UniformBspline(q, dt), modes, start_time, judge, yaw0, P_.yaw);
    };

    // 4. NLopt LD_LBFGS (TABV).
    const auto t_opt = Clock::now();
    const Eigen::Index n = fit.q.cols();
    Opt o;
    o.self = this;
    o.q = fit.q;
    o.grad.resize(3, n);
    o.use_endpoint = !out.front_end_reached_goal && P_.lambda_endpoint > 0.0;
    o.term = &termination;
    const Eigen::Index last_free = out.front_end_reached_goal ? n - 3 : n;
    std::vector<double> x, lb, ub;
    for (Eigen::Index c = 3; c < last_free; ++c)
      for (int a = 0; a < 3; ++a) {
        if (a == 2 && fit.modes[static_cast<std::size_t>(c)] == Mode::Ground) continue;
        o.vars.emplace_back(static_cast<int>(c), a);
        x.push_back(fit.q(a, c));
        lb.push_back(fit.q(a, c) - P_.variable_box);
        ub.push_back(fit.q(a, c) + P_.variable_box);
      }
    ctx_.order = 3;
    ctx_.dt = fit.ts;
    ctx_.max_vel = problem.limits.max_vel;
    ctx_.max_acc = problem.limits.max_acc;
    ctx_.max_jerk = problem.limits.max_jerk;
    ctx_.ground.assign(static_cast<std::size_t>(n), 0);
    for (Eigen::Index c = 0; c < n; ++c) ctx_.ground[static_cast<std::size_t>(c)] = fit.modes[static_cast<std::size_t>(c)] == Mode::Ground;
    for (CostTerm* t : std::initializer_list<CostTerm*>{&smooth_, &dist_, &feas_, &end_, &curv_}) t->set_context(&ctx_);
    dist_.set_field(&esdf_);
    end_.set_goal(path.path.empty() ? fit.q.col(n - 1) : path.path.back().p);
    std::string opt_note;
    bool opt_ran = false;
    if (!x.empty()) {
      opt_ran = true;
      nlopt::opt solver(nlopt::LD_LBFGS, static_cast<unsigned>(x.size()));
      solver.set_min_objective(&EsdfPlanner::objective, &o);
      solver.set_maxeval(P_.max_evaluations);
      if (P_.max_time_ms > 0.0) solver.set_maxtime(P_.max_time_ms * 1e-3);
      solver.set_xtol_rel(P_.xtol_rel);
      solver.set_lower_bounds(lb);
      solver.set_upper_bounds(ub);
      double fmin = 0.0;
      std::vector<double> xs = x;
      try {
        const nlopt::result r = solver.optimize(xs, fmin);
        opt_note = r == nlopt::MAXEVAL_REACHED ? "max evaluations" : (r == nlopt::MAXTIME_REACHED ? "max time" : "converged");
      } catch (const nlopt::forced_stop&) {
        opt_note = "stopped by the Termination";
      } catch (const nlopt::roundoff_limited&) {
        opt_note = "roundoff limited (best point kept)";
      } catch (const std::runtime_error& e) {
        opt_note = std::string("nlopt: ") + e.what() + " (best point kept)";
      }
      if (!o.best_x.empty()) x = o.best_x;
      for (std::size_t v = 0; v < o.vars.size(); ++v) o.q(o.vars[v].second, o.vars[v].first) = x[v];
    }
    out.optimize.iterations = o.evaluations;
    out.optimize.solver_runs = opt_ran ? 1 : 0;
    out.optimize.final_cost = opt_ran ? o.best : 0.0;
    if (opt_ran) {
      evaluate(o);
      out.optimize.term_costs[std::string(smooth_.name())] = smooth_.weight() * smooth_.last_value();
      out.optimize.term_costs[std::string(dist_.name())] = dist_.weight() * dist_.last_value();
      out.optimize.term_costs[std::string(feas_.name())] = feas_.weight() * feas_.last_value();
      if (o.use_endpoint) out.optimize.term_costs[std::string(end_.name())] = end_.weight() * end_.last_value();
      out.optimize.term_costs[std::string(curv_.name())] = curv_.weight() * curv_.last_value();
    }
    out.timings.optimize_ms = ms_since(t_opt);
    if (termination.expired())
      return finish(termination.cancelled() ? PlanStatus::Cancelled : PlanStatus::Timeout, "stopped in the optimiser");

    // 5. Time re-allocation (TABV reallocateTime <= 3; EGO's uniform version here).
    const auto t_ref = Clock::now();
    UniformBspline sp(o.q, fit.ts);
    hold_floor(o.q, fit.modes, ground_z);
    // The re-fit keeps the start state; the end is brought to rest (the search's end acceleration
    // does not shrink with the stretch and kept most trajectories over the limit).
    BoundaryDerivatives rbd = fit.bd;
    rbd.end_acc.setZero();
    sp = reallocate_until_feasible(UniformBspline(o.q, fit.ts), rbd, problem.limits, P_.feasibility_tolerance,
                                   P_.max_reallocations, fit.modes, ground_z);
    out.timings.refine_ms = ms_since(t_ref);
    out.optimize.control_points = sp.control_points();
    out.optimize.knot_interval = sp.knot_interval();
    out.optimize.modes = fit.modes;
    out.optimize.message = opt_note;
    std::string why;
    {
      Trajectory tr = make_traj(sp.control_points(), sp.knot_interval(), fit.modes);
      if (trajectory_usable(tr, m, check_body, problem.limits, P_.feasibility_tolerance, check_dt, K, 1.0, &why)) {
        out.optimize.status = opt_note.rfind("max", 0) == 0 ? OptimizeStatus::MaxIterations : OptimizeStatus::Converged;
        out.optimize.collision_free = out.optimize.feasible = true;
        out.trajectory = std::move(tr);
        return finish(fe_status, "optimised (" + opt_note + ")");
      }
    }
    out.optimize.status = OptimizeStatus::Infeasible;
    std::string msg = "optimised trajectory " + why;

    // 6. Fallback: fits of the front-end path (denser knots hug it better).
    if (P_.fallback_to_front_end) {
      for (int div = 1; div <= 6; ++div) {
        const SampledFit f = div == 1 ? fit : fit_search(path, ts / div, P_.min_segments * div, ground_z);
        const UniformBspline fs = reallocate_until_feasible(UniformBspline(f.q, f.ts), f.bd, problem.limits,
                                                            P_.feasibility_tolerance, 3, f.modes, ground_z);
        Trajectory tr = make_traj(fs.control_points(), fs.knot_interval(), f.modes);
        if (trajectory_usable(tr, m, check_body, problem.limits, P_.feasibility_tolerance, check_dt, K, 1.0, &why)) {
          out.trajectory = std::move(tr);
          out.used_fallback = true;
          return finish(fe_status, msg + "; using the B-spline fitted to the front-end path");
        }
      }
      msg += "; the front-end fit " + why;
    }
    return finish(PlanStatus::OptimizerFailed, msg);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    return finish(PlanStatus::OptimizerFailed, std::string("internal error: ") + e.what());
  }
}

}  // namespace

std::unique_ptr<LocalPlanner> make_esdf_planner(const EsdfPlannerParams& params) {
  if (Status s = params.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message());
  return std::make_unique<EsdfPlanner>(params);
}

}  // namespace henav::plan
