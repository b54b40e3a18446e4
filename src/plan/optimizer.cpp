#include "henav/plan/optimizer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <new>
#include <stdexcept>
#include <utility>

#include <nlopt.hpp>

#include "henav/core/error.hpp"
#include "henav/plan/costs/collision.hpp"
#include "henav/plan/costs/curvature.hpp"
#include "henav/plan/costs/feasibility.hpp"
#include "henav/plan/costs/fitness.hpp"
#include "henav/plan/costs/smoothness.hpp"

namespace henav::plan {

Status OptimizerParams::validate() const {
  const auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!nonneg(lambda_smooth)) return Status::failure("OptimizerParams.lambda_smooth: must be finite and >= 0");
  if (!nonneg(lambda_collision)) return Status::failure("OptimizerParams.lambda_collision: must be finite and >= 0");
  if (!nonneg(lambda_feasibility)) return Status::failure("OptimizerParams.lambda_feasibility: must be finite and >= 0");
  if (!nonneg(lambda_fitness)) return Status::failure("OptimizerParams.lambda_fitness: must be finite and >= 0");
  if (!nonneg(lambda_curvature)) return Status::failure("OptimizerParams.lambda_curvature: must be finite and >= 0");
  if (!(std::isfinite(kappa_max) && kappa_max > 0.0)) return Status::failure("OptimizerParams.kappa_max: must be > 0");
  if (!(std::isfinite(dist0) && dist0 > 0.0)) return Status::failure("OptimizerParams.dist0: must be > 0");
  if (!(std::isfinite(control_point_distance) && control_point_distance > 0.0))
    return Status::failure("OptimizerParams.control_point_distance: must be > 0");
  if (!nonneg(feasibility_tolerance)) return Status::failure("OptimizerParams.feasibility_tolerance: must be >= 0");
  if (lbfgs_memory < 1 || lbfgs_memory > 1000) return Status::failure("OptimizerParams.lbfgs_memory: must be in 1..1000");
  if (max_iterations < 1) return Status::failure("OptimizerParams.max_iterations: must be >= 1");
  if (!(std::isfinite(epsilon_rebound) && epsilon_rebound > 0.0))
    return Status::failure("OptimizerParams.epsilon_rebound: must be > 0");
  if (!(std::isfinite(epsilon_refine) && epsilon_refine > 0.0))
    return Status::failure("OptimizerParams.epsilon_refine: must be > 0");
  if (max_rebounds < 0) return Status::failure("OptimizerParams.max_rebounds: must be >= 0");
  if (max_restarts < 0) return Status::failure("OptimizerParams.max_restarts: must be >= 0");
  if (rebound_min_evaluations < 0) return Status::failure("OptimizerParams.rebound_min_evaluations: must be >= 0");
  if (!nonneg(rebound_smoothness)) return Status::failure("OptimizerParams.rebound_smoothness: must be >= 0");
  if (max_refine_rounds < 1) return Status::failure("OptimizerParams.max_refine_rounds: must be >= 1");
  const Status a = astar.validate();
  if (!a) return Status::failure("OptimizerParams.astar: " + a.message());
  return Status::ok();
}

Status OptimizeProblem::validate(Eigen::Index num_control_points) const {
  if (map == nullptr) return Status::failure("OptimizeProblem.map: must not be null");
  if (!(std::isfinite(knot_interval) && knot_interval > 0.0))
    return Status::failure("OptimizeProblem.knot_interval: must be finite and > 0");
  const Status l = limits.validate();
  if (!l) return Status::failure("OptimizeProblem.limits: " + l.message());
  if (!modes.empty() && static_cast<Eigen::Index>(modes.size()) != num_control_points)
    return Status::failure("OptimizeProblem.modes: size must be 0 or the number of control points");
  if (!std::isfinite(ground_judge.ground_height) || !std::isfinite(ground_judge.threshold) ||
      !std::isfinite(ground_judge.hysteresis))
    return Status::failure("OptimizeProblem.ground_judge: values must be finite");
  return Status::ok();
}

std::string_view to_string(OptimizeStatus status) noexcept {
  switch (status) {
    case OptimizeStatus::Converged: return "Converged";
    case OptimizeStatus::MaxIterations: return "MaxIterations";
    case OptimizeStatus::Timeout: return "Timeout";
    case OptimizeStatus::Infeasible: return "Infeasible";
    case OptimizeStatus::NumericalFailure: return "NumericalFailure";
    case OptimizeStatus::InvalidInput: return "InvalidInput";
    case OptimizeStatus::Cancelled: return "Cancelled";
  }
  return "Unknown";
}

PlanStatus to_plan_status(OptimizeStatus status) noexcept {
  switch (status) {
    case OptimizeStatus::Converged:
    case OptimizeStatus::MaxIterations: return PlanStatus::Success;
    case OptimizeStatus::Timeout: return PlanStatus::Timeout;
    case OptimizeStatus::Cancelled: return PlanStatus::Cancelled;
    case OptimizeStatus::InvalidInput: return PlanStatus::InvalidInput;
    default: return PlanStatus::OptimizerFailed;
  }
}

namespace {

enum class StopReason : std::uint8_t { None, Converged, Rebound, Timeout, Cancelled, Numerical };

// How one solver run ended.
enum class RunEnd : std::uint8_t { Converged, MaxIterations, Rebound, Timeout, Cancelled, Numerical };

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

struct BsplineOptimizer::Impl {
  explicit Impl(const OptimizerParams& p)
      : params(p),
        astar(p.astar),
        smooth(p.lambda_smooth),
        coll(p.lambda_collision, p.dist0),
        feas(p.lambda_feasibility, p.enable_jerk),
        curv(p.lambda_curvature, p.kappa_max),
        fit(p.lambda_fitness) {
    for (CostTerm* t : all_terms()) t->set_context(&ctx);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  std::vector<CostTerm*> all_terms() { return {&smooth, &coll, &feas, &curv, &fit}; }

  // ---- setup -----------------------------------------------------------------------------
  void set_variables(Eigen::Index n) {
    var_row.clear();
    var_col.clear();
    for (Eigen::Index c = ctx.order; c < n - ctx.order; ++c)
      for (int r = 0; r < 3; ++r) {
        if (r == 2 && ctx.is_ground(c)) continue;  // ground z is held, not optimised
        var_row.push_back(r);
        var_col.push_back(static_cast<int>(c));
      }
    x.resize(var_row.size());
    best_x.resize(var_row.size());
    stop_x.resize(var_row.size());
    grad.resize(3, n);
  }
  void pack(std::vector<double>& out) const {
    for (std::size_t k = 0; k < var_row.size(); ++k) out[k] = q(var_row[k], var_col[k]);
  }
  void unpack(const double* in) {
    for (std::size_t k = 0; k < var_row.size(); ++k) q(var_row[k], var_col[k]) = in[k];
  }
  void snap_ground() {
    for (Eigen::Index c = 0; c < q.cols(); ++c)
      if (ctx.is_ground(c)) q(2, c) = ground_height;
  }

  // ---- map helpers -----------------------------------------------------------------------
  bool occupied(const Eigen::Vector3d& p) const { return map->is_occupied_inflated(p); }

  // Last control point index the checks cover (EGO: only about the first 2/3).
  Eigen::Index check_end() const {
    const Eigen::Index n = q.cols();
    if (params.check_whole_trajectory) return n - ctx.order;
    return n - ctx.order - (n - 2 * ctx.order) / 3;
  }

  // Dense check of the spline over [0, duration] (or its first 2/3). Returns the first
  // colliding time or a negative value.
  double first_collision(const Eigen::MatrixXd& cp, double ts) const {
    const UniformBspline s(cp, ts);
    const double t_stop = params.check_whole_trajectory ? s.duration() : s.duration() * 2.0 / 3.0;
    const double res = map->resolution();
    const Eigen::Index spans = cp.cols() - 3;
    for (Eigen::Index sp = 0; sp < spans; ++sp) {
      const double t0 = sp * ts;
      if (t0 > t_stop) break;
      double len = 0.0;
      for (int k = 0; k < 3; ++k) len += (cp.col(sp + k + 1) - cp.col(sp + k)).norm();
      // The span's curve is shorter than its polygon: samples at most half a cell apart.
      const int m = std::max(1, static_cast<int>(std::ceil(len / (0.5 * res))));
      for (int k = 0; k < m; ++k) {
        const double t = t0 + ts * k / m;
        if (t > t_stop) break;
        if (occupied(s.evaluate(t))) return t;
      }
    }
    if (params.check_whole_trajectory && occupied(s.evaluate(s.duration()))) return s.duration();
    return -1.0;
  }

  // ---- {p, v} pairs (EGO §2.4) -----------------------------------------------------------
  bool optimised(Eigen::Index j) const { return j >= ctx.order && j < q.cols() - ctx.order; }

  // Surface point along `dir` from Q back towards it, starting at `r` (EGO's ray march).
  Eigen::Vector3d surface_point(const Eigen::Vector3d& qj, const Eigen::Vector3d& dir, double length) const {
    const double res = map->resolution();
    for (double a = length; a >= 0.0; a -= res) {
      const bool occ = occupied(qj + a * dir);
      if (occ || a < res) return qj + (occ ? a + res : a) * dir;
    }
    return qj;
  }

  // Where the plane through qj with normal l cuts the guide path (searching from the middle).
  bool plane_crossing(const std::vector<Eigen::Vector3d>& path, const Eigen::Vector3d& qj, const Eigen::Vector3d& l,
                      Eigen::Vector3d* r) const {
    const int np = static_cast<int>(path.size());
    if (np < 2) return false;
    int k = np / 2;
    double val = (path[static_cast<std::size_t>(k)] - qj).dot(l);
    const int dir = val < 0.0 ? 1 : -1;  // walk towards the crossing
    for (int step = 0; step < np; ++step) {
      const int kn = k + dir;
      if (kn < 0 || kn >= np) return false;
      const double vn = (path[static_cast<std::size_t>(kn)] - qj).dot(l);
      if ((val <= 0.0 && vn >= 0.0) || (val >= 0.0 && vn <= 0.0)) {
        const double den = val - vn;
        const double w = std::fabs(den) > 1e-12 ? val / den : 0.0;
        *r = path[static_cast<std::size_t>(k)] + w * (path[static_cast<std::size_t>(kn)] - path[static_cast<std::size_t>(k)]);
        return true;
      }
      k = kn;
      val = vn;
    }
    return false;
  }

  // Adds pairs for the control points strictly between in and out; returns how many.
  int generate_pairs(Eigen::Index in, Eigen::Index out, const std::vector<Eigen::Vector3d>& path) {
    int added_count = 0;
    if (out - in == 1) {  // EGO corner case: one pair for Q_in (or Q_out when Q_in is fixed)
      const Eigen::Vector3d mid = 0.5 * (q.col(in) + q.col(out));
      Eigen::Vector3d r;
      if (!plane_crossing(path, mid, q.col(out) - q.col(in), &r) || (r - mid).norm() <= 0.01) return 0;
      const Eigen::Index j = optimised(in) ? in : out;
      if (!optimised(j)) return 0;
      PvPair pr;
      pr.p = q.col(j);
      pr.v = (r - mid).normalized();
      coll.add_pair(j, pr);
      return 1;
    }
    std::fill(added.begin(), added.end(), 0);
    for (Eigen::Index j = in + 1; j < out; ++j) {
      if (!optimised(j)) continue;
      const Eigen::Vector3d qj = q.col(j);
      Eigen::Vector3d r;
      if (!plane_crossing(path, qj, q.col(j + 1) - q.col(j - 1), &r)) continue;
      const double len = (r - qj).norm();
      if (!(len > 1e-5)) continue;
      PvPair pr;
      pr.v = (r - qj) / len;
      pr.p = surface_point(qj, pr.v, len);
      coll.add_pair(j, pr);
      added[static_cast<std::size_t>(j)] = 1;
      ++added_count;
    }
    if (added_count == 0) return 0;
    // Points that got no pair copy their nearest neighbour's (EGO's propagation).
    Eigen::Index first = in + 1;
    while (first < out && !added[static_cast<std::size_t>(first)]) ++first;
    for (Eigen::Index j = first - 1; j > in; --j)
      if (optimised(j) && optimised(j + 1) && !coll.pairs(j + 1).empty()) {
        coll.add_pair(j, coll.pairs(j + 1).back());
        ++added_count;
      }
    for (Eigen::Index j = first + 1; j < out; ++j)
      if (!added[static_cast<std::size_t>(j)] && optimised(j) && optimised(j - 1) && !coll.pairs(j - 1).empty()) {
        coll.add_pair(j, coll.pairs(j - 1).back());
        ++added_count;
      }
    return added_count;
  }

  // Colliding stretches of the control polygon (EGO initControlPoints, §2.2), as (in, out).
  void find_segments() {
    segments.clear();
    const double step = 0.5 * map->resolution();
    const Eigen::Index last = std::min<Eigen::Index>(check_end(), q.cols() - 1);
    bool in_seg = false;
    int free_run = 0;
    Eigen::Index in_id = 0;
    for (Eigen::Index i = ctx.order; i <= last; ++i) {
      const Eigen::Vector3d a = q.col(i - 1), b = q.col(i);
      const int m = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
      for (int k = 0; k < m; ++k) {
        const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(k) / m);
        if (occupied(p)) {
          if (!in_seg) {
            in_seg = true;
            in_id = i - 1;
          }
          free_run = 0;
        } else if (in_seg && ++free_run > 2) {
          segments.emplace_back(in_id, i);
          in_seg = false;
        }
      }
    }
    if (in_seg) segments.emplace_back(in_id, last);
    // Merge overlapping stretches.
    std::size_t w = 0;
    for (std::size_t r = 0; r < segments.size(); ++r) {
      if (w > 0 && segments[r].first <= segments[w - 1].second)
        segments[w - 1].second = std::max(segments[w - 1].second, segments[r].second);
      else
        segments[w++] = segments[r];
    }
    segments.resize(w);
  }

  // Colliding stretches of the SPLINE (ours, used on restarts): the polygon can be free while
  // the curve cuts a corner, and then EGO's polygon walk finds nothing new and every restart
  // repeats the same failure. A colliding knot span sp is shaped by Q_sp .. Q_sp+3, so the
  // stretch runs from Q_sp to Q_sp+3, widened until both ends are free.
  void find_spline_segments() {
    segments.clear();
    const Eigen::Index n = q.cols();
    const double ts = ctx.dt;
    const UniformBspline sp_curve(q, ts);
    const double res = map->resolution();
    const double t_stop = params.check_whole_trajectory ? sp_curve.duration() : sp_curve.duration() * 2.0 / 3.0;
    for (Eigen::Index sp = 0; sp + 3 < n; ++sp) {
      if (sp * ts > t_stop) break;
      double len = 0.0;
      for (int k = 0; k < 3; ++k) len += (q.col(sp + k + 1) - q.col(sp + k)).norm();
      const int m = std::max(1, static_cast<int>(std::ceil(len / (0.5 * res))));
      bool hit = false;
      for (int k = 0; k <= m && !hit; ++k) hit = occupied(sp_curve.evaluate(sp * ts + ts * k / m));
      if (!hit) continue;
      Eigen::Index in = sp, out = sp + 3;
      while (in > 0 && occupied(q.col(in))) --in;
      while (out < n - 1 && occupied(q.col(out))) ++out;
      if (!segments.empty() && in <= segments.back().second)
        segments.back().second = std::max(segments.back().second, out);
      else
        segments.emplace_back(in, out);
    }
  }

  // A guide search within what is left of max_guide_expansions; nullptr once it is spent.
  const GuideAStarResult* guide(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const std::size_t budget = guide_budget;
    if (budget > 0 && guide_expansions >= budget) {
      guide_budget_spent = true;
      return nullptr;
    }
    const GuideAStarResult& r = astar.search(a, b, *map, *termination, budget > 0 ? budget - guide_expansions : 0);
    guide_expansions += r.expansions;
    if (r.status == GuideAStarStatus::BudgetSpent) guide_budget_spent = true;
    return &r;
  }

  // Pairs for every colliding stretch of the current polygon (first call, EGO) or spline
  // (restarts). Returns pairs added.
  int init_pairs(bool first) {
    if (first) {
      find_segments();
    } else {
      find_spline_segments();
    }
    int n_added = 0;
    for (const auto& [in, out] : segments) {
      if (termination->expired()) break;
      const GuideAStarResult* r = guide(q.col(in), q.col(out));
      if (!r || r->status != GuideAStarStatus::Found) continue;  // EGO: a failed search drops the stretch
      n_added += generate_pairs(in, out, r->path);
    }
    return n_added;
  }

  // EGO check_collision_and_rebound (§2.6): new obstacles on control points get new pairs.
  bool check_and_rebound() {
    const double res = map->resolution();
    const Eigen::Index n = q.cols();
    const Eigen::Index last = std::min<Eigen::Index>(check_end(), n - 1);
    bool any = false;
    for (Eigen::Index i = ctx.order - 1; i <= last; ++i) {
      if (!occupied(q.col(i))) continue;
      bool is_new = true;
      for (const PvPair& pr : coll.pairs(i))
        if ((q.col(i) - pr.p).dot(pr.v) < res) {
          is_new = false;
          break;
        }
      if (!is_new) continue;
      Eigen::Index in = i - 1;
      while (in > 0 && occupied(q.col(in))) --in;
      Eigen::Index out = i + 1;
      while (out < n && occupied(q.col(out))) ++out;
      if (out >= n) break;  // EGO: "terminal point in obstacle"
      const GuideAStarResult* r = guide(q.col(in), q.col(out));
      if (r && r->status == GuideAStarStatus::Found && generate_pairs(in, out, r->path) > 0) any = true;
      i = out;
    }
    return any;
  }

  // ---- objective -------------------------------------------------------------------------
  static double trampoline(unsigned n, const double* xv, double* g, void* data) {
    return static_cast<Impl*>(data)->objective(n, xv, g);
  }

  double evaluate_terms() {
    grad.setZero();
    double f = 0.0;
    for (CostTerm* t : active) f += t->evaluate(q, grad);
    return f;
  }

  double objective(unsigned n, const double* xv, double* g) {
    if (stop != StopReason::None) {  // stopping: keep the solver quiet until it returns
      if (g) std::fill(g, g + n, 0.0);
      return best_f;
    }
    ++evals;
    ++total_evals;
    unpack(xv);
    const double f = evaluate_terms();
    double gnorm2 = 0.0, xnorm2 = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      const double gk = grad(var_row[k], var_col[k]);
      if (g) g[k] = gk;
      gnorm2 += gk * gk;
      const double xk = xv[k] - anchor[var_row[k]];
      xnorm2 += xk * xk;
    }
    if (!std::isfinite(f) || !std::isfinite(gnorm2)) {
      stop = StopReason::Numerical;
      opt->force_stop();
      if (g) std::fill(g, g + n, 0.0);
      return std::numeric_limits<double>::max();
    }
    if (f < best_f) {
      best_f = f;
      std::copy(xv, xv + n, best_x.begin());
    }
    if (termination->expired()) {
      stop = termination->cancelled() ? StopReason::Cancelled : StopReason::Timeout;
      opt->force_stop();
      return f;
    }
    // EGO's LBFGS-Lite test |g| / max(1, |x|) < epsilon, with x measured from the first
    // (fixed) control point: in world coordinates the test depends on where the map origin is,
    // and 8 m from it stops the solver while points are still centimetres inside obstacles.
    if (std::sqrt(gnorm2) < epsilon * std::max(1.0, std::sqrt(xnorm2))) {
      stop = StopReason::Converged;
      std::copy(xv, xv + n, stop_x.begin());
      opt->force_stop();
      return f;
    }
    if (rebound_mode && rebounds < params.max_rebounds && evals > params.rebound_min_evaluations) {
      const double denom = static_cast<double>(std::max<Eigen::Index>(1, q.cols() - 2 * ctx.order));
      if (smooth.last_value() / denom < params.rebound_smoothness && check_and_rebound()) {
        stop = StopReason::Rebound;
        std::copy(xv, xv + n, stop_x.begin());
        opt->force_stop();
      }
    }
    return f;
  }

  // One L-BFGS run from the current q; leaves the chosen iterate in q.
  RunEnd run(double eps, bool rebound, std::string* message) {
    epsilon = eps;
    rebound_mode = rebound;
    stop = StopReason::None;
    evals = 0;
    best_f = std::numeric_limits<double>::infinity();
    ++solver_runs;
    pack(x);
    std::copy(x.begin(), x.end(), best_x.begin());
    for (int r = 0; r < 3; ++r) anchor[r] = q(r, 0);
    RunEnd end = RunEnd::Converged;
    bool numeric_error = false;
    try {
      nlopt::opt o(nlopt::LD_LBFGS, static_cast<unsigned>(x.size()));
      opt = &o;
      o.set_min_objective(&Impl::trampoline, this);
      o.set_maxeval(params.max_iterations);
      o.set_vector_storage(static_cast<unsigned>(params.lbfgs_memory));
      // The gradient test above is the convergence criterion; these only catch stalls.
      o.set_ftol_rel(1e-10);
      o.set_xtol_rel(1e-10);
      double f = 0.0;
      const nlopt::result r = o.optimize(x, f);
      end = r == nlopt::MAXEVAL_REACHED ? RunEnd::MaxIterations : RunEnd::Converged;
    } catch (const nlopt::forced_stop&) {
      // Our own stop: the reason says why.
    } catch (const nlopt::roundoff_limited&) {
      end = RunEnd::Converged;  // the line search can make no more progress: use the best point
    } catch (const std::invalid_argument& e) {
      numeric_error = true;
      if (message) *message = std::string("NLopt invalid argument: ") + e.what();
    } catch (const std::bad_alloc&) {
      numeric_error = true;
      if (message) *message = "NLopt out of memory";
    } catch (const std::runtime_error& e) {
      // NLOPT_FAILURE from LD_LBFGS is its line search giving up, like roundoff_limited: with
      // a finite best point, use it and let the collision and feasibility checks that follow
      // judge it. Without one it is a real failure.
      if (std::isfinite(best_f)) {
        end = RunEnd::Converged;
      } else {
        numeric_error = true;
        if (message) *message = std::string("NLopt failure: ") + e.what();
      }
    }
    opt = nullptr;
    switch (stop) {
      case StopReason::Converged: end = RunEnd::Converged; break;
      case StopReason::Rebound: end = RunEnd::Rebound; break;
      case StopReason::Timeout: end = RunEnd::Timeout; break;
      case StopReason::Cancelled: end = RunEnd::Cancelled; break;
      case StopReason::Numerical: end = RunEnd::Numerical; break;
      case StopReason::None: break;
    }
    if (numeric_error && stop == StopReason::None) end = RunEnd::Numerical;
    const bool use_stop_x = stop == StopReason::Converged || stop == StopReason::Rebound;
    if (use_stop_x)
      unpack(stop_x.data());
    else if (std::isfinite(best_f))
      unpack(best_x.data());
    else
      unpack(x.data());  // nothing evaluated: the start point
    if (end == RunEnd::Numerical && message && message->empty()) *message = "non-finite cost or gradient";
    return end;
  }

  OptimizerParams params;
  GuideAStar astar;
  SmoothnessCost smooth;
  CollisionCost coll;
  FeasibilityCost feas;
  CurvatureCost curv;
  FitnessCost fit;
  CostContext ctx;
  std::vector<CostTerm*> active;

  const map::OccupancyQuery* map = nullptr;
  const Termination* termination = nullptr;
  double ground_height = 0.1;
  Eigen::MatrixXd q, grad;
  std::vector<int> var_row, var_col;
  std::vector<double> x, best_x, stop_x;
  std::vector<std::uint8_t> added;
  std::vector<std::pair<Eigen::Index, Eigen::Index>> segments;

  nlopt::opt* opt = nullptr;
  StopReason stop = StopReason::None;
  double epsilon = 0.01;
  bool rebound_mode = true;
  int evals = 0;
  int total_evals = 0;
  std::size_t guide_budget = 0;  // OptimizerParams::max_guide_expansions
  std::size_t guide_expansions = 0;
  bool guide_budget_spent = false;
  int solver_runs = 0;
  int rebounds = 0;
  double best_f = 0.0;
  double anchor[3] = {0.0, 0.0, 0.0};
};

BsplineOptimizer::BsplineOptimizer(const OptimizerParams& params) : params_(params) {
  const Status s = params_.validate();
  if (!s) throw Error(ErrorCode::InvalidArgument, s.message(), "BsplineOptimizer");
  impl_ = std::make_unique<Impl>(params_);
}
BsplineOptimizer::~BsplineOptimizer() = default;
BsplineOptimizer::BsplineOptimizer(BsplineOptimizer&&) noexcept = default;
BsplineOptimizer& BsplineOptimizer::operator=(BsplineOptimizer&&) noexcept = default;

OptimizeSummary BsplineOptimizer::optimize(const Eigen::MatrixXd& initial, const OptimizeProblem& problem,
                                           const Termination& termination) {
  OptimizeSummary out;
  out.control_points = initial;
  out.knot_interval = problem.knot_interval;
  Impl& im = *impl_;
  const int order = im.ctx.order;

  // ---- input checks (statuses, never throws) ----
  if (initial.rows() != 3 || initial.cols() < 2 * order + 1) {
    out.status = OptimizeStatus::InvalidInput;
    out.message = "initial control points must be 3 x N with N >= 7";
    return out;
  }
  if (!initial.allFinite()) {
    out.status = OptimizeStatus::InvalidInput;
    out.message = "initial control points contain NaN or inf";
    return out;
  }
  if (const Status s = problem.validate(initial.cols()); !s) {
    out.status = OptimizeStatus::InvalidInput;
    out.message = s.message();
    return out;
  }
  if (termination.expired()) {
    out.status = termination.cancelled() ? OptimizeStatus::Cancelled : OptimizeStatus::Timeout;
    out.message = "terminated before the first iteration";
    return out;
  }

  const auto t_start = std::chrono::steady_clock::now();
  const Eigen::Index n = initial.cols();
  im.map = problem.map;
  im.termination = &termination;
  im.ground_height = problem.ground_judge.ground_height;
  im.q = initial;
  im.ctx.dt = problem.knot_interval;
  im.ctx.max_vel = problem.limits.max_vel;
  im.ctx.max_acc = problem.limits.max_acc;
  im.ctx.max_jerk = problem.limits.max_jerk;
  // Modes: from the front end, else metric z with hysteresis.
  out.modes.resize(static_cast<std::size_t>(n));
  Mode prev = problem.ground_judge.classify(initial(2, 0));
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    out.modes[u] = problem.modes.empty() ? problem.ground_judge.classify(initial(2, i), prev) : problem.modes[u];
    prev = out.modes[u];
  }
  im.ctx.ground.resize(static_cast<std::size_t>(n));
  bool any_ground = false;
  for (std::size_t i = 0; i < out.modes.size(); ++i) {
    im.ctx.ground[i] = out.modes[i] == Mode::Ground ? 1 : 0;
    any_ground = any_ground || im.ctx.ground[i];
  }
  im.snap_ground();
  im.set_variables(n);
  im.added.assign(static_cast<std::size_t>(n), 0);
  im.total_evals = 0;
  im.guide_budget = params_.max_guide_expansions;
  im.guide_expansions = 0;
  im.guide_budget_spent = false;
  im.solver_runs = 0;
  im.rebounds = 0;
  im.smooth.set_weight(params_.lambda_smooth);
  im.coll.set_weight(params_.lambda_collision);
  im.feas.set_weight(params_.lambda_feasibility);
  im.curv.set_weight(params_.lambda_curvature);
  im.fit.set_weight(params_.lambda_fitness);
  im.coll.reset(n);
  im.active = {&im.smooth, &im.coll, &im.feas};
  if (any_ground) im.active.push_back(&im.curv);

  const auto finish = [&](OptimizeStatus st) {
    out.status = st;
    out.control_points = im.q;
    out.knot_interval = im.ctx.dt;
    out.iterations = im.total_evals;
    out.solver_runs = im.solver_runs;
    out.rebounds = im.rebounds;
    out.pairs = im.coll.total_pairs();
    out.guide_expansions = im.guide_expansions;
    out.guide_budget_spent = im.guide_budget_spent;
    // Every term used, at the final control points and weights.
    std::vector<CostTerm*> report = {&im.smooth, &im.coll, &im.feas};
    if (any_ground) report.push_back(&im.curv);
    if (out.refine_rounds > 0) report.push_back(&im.fit);
    im.grad.setZero(3, im.q.cols());
    out.final_cost = 0.0;
    out.term_costs.clear();
    for (CostTerm* t : report) {
      const double c = t->evaluate(im.q, im.grad);
      out.term_costs[std::string(t->name())] = c;
      out.final_cost += c;
    }
    return out;
  };

  // ---- rebound stage (§2.6) ----
  im.init_pairs(true);
  RunEnd last = RunEnd::Converged;
  bool collision_free = false;
  for (;;) {
    std::string msg;
    last = im.run(params_.epsilon_rebound, true, &msg);
    if (last == RunEnd::Timeout || last == RunEnd::Cancelled) {
      out.rebound_ms = ms_since(t_start);
      out.message = "deadline passed in the rebound stage";
      return finish(last == RunEnd::Timeout ? OptimizeStatus::Timeout : OptimizeStatus::Cancelled);
    }
    if (last == RunEnd::Numerical) {
      out.rebound_ms = ms_since(t_start);
      out.message = msg;
      return finish(OptimizeStatus::NumericalFailure);
    }
    if (last == RunEnd::Rebound) {
      ++im.rebounds;
      continue;
    }
    const double tc = im.first_collision(im.q, im.ctx.dt);
    if (tc < 0.0) {
      collision_free = true;
      break;
    }
    if (tc <= im.ctx.dt) {
      out.rebound_ms = ms_since(t_start);
      out.message = "trajectory start (first control points) in an obstacle";
      return finish(OptimizeStatus::Infeasible);
    }
    if (out.restarts >= params_.max_restarts || im.guide_budget_spent) break;
    ++out.restarts;
    im.coll.set_weight(im.coll.weight() * 2.0);  // EGO: lambda_c doubled per restart
    im.init_pairs(false);
  }
  out.rebound_ms = ms_since(t_start);
  out.collision_free = collision_free;
  if (!collision_free) {
    out.message = "still in collision after " + std::to_string(out.restarts) + " restarts";
    if (im.guide_budget_spent) out.message += " (max_guide_expansions spent)";
    return finish(OptimizeStatus::Infeasible);
  }

  // ---- refinement (§2.7-2.8) ----
  const auto t_refine = std::chrono::steady_clock::now();
  const double v_max = problem.limits.max_vel, a_max = problem.limits.max_acc;
  FeasibilityReport rep =
      UniformBspline(im.q, im.ctx.dt)
          .check_feasibility(v_max, a_max, params_.feasibility_tolerance, params_.velocity_check);
  if (!rep.feasible && params_.refine) {
    im.active = {&im.smooth, &im.fit, &im.feas};
    if (any_ground) im.active.push_back(&im.curv);
    std::vector<Eigen::Vector3d> ref;
    for (int round = 0; round < params_.max_refine_rounds && !rep.feasible; ++round) {
      const UniformBspline cur(im.q, im.ctx.dt);
      const UniformBspline vel = cur.derivative(), acc = vel.derivative();
      BoundaryDerivatives bd;
      bd.start_vel = vel.evaluate(0.0);
      bd.end_vel = vel.evaluate(cur.duration());
      bd.start_acc = acc.evaluate(0.0);
      bd.end_acc = acc.evaluate(cur.duration());
      const UniformBspline stretched = cur.reallocate_time(rep.ratio, bd, &ref);
      const Eigen::MatrixXd start_q = stretched.control_points();
      const double old_ts = im.ctx.dt;
      im.ctx.dt = stretched.knot_interval();
      out.time_ratio *= im.ctx.dt / old_ts;
      ++out.refine_rounds;
      im.fit.set_reference(ref);
      im.fit.set_weight(params_.lambda_fitness);
      bool accepted = false;
      for (int attempt = 0; attempt < 3 && !accepted; ++attempt) {  // EGO's retry, made live
        im.q = start_q;
        im.snap_ground();
        std::string msg;
        last = im.run(params_.epsilon_refine, false, &msg);
        if (last == RunEnd::Timeout || last == RunEnd::Cancelled) {
          out.refine_ms = ms_since(t_refine);
          out.message = "deadline passed in refinement";
          return finish(last == RunEnd::Timeout ? OptimizeStatus::Timeout : OptimizeStatus::Cancelled);
        }
        if (last == RunEnd::Numerical) {
          out.refine_ms = ms_since(t_refine);
          out.message = msg;
          return finish(OptimizeStatus::NumericalFailure);
        }
        accepted = im.first_collision(im.q, im.ctx.dt) < 0.0;
        if (!accepted) im.fit.set_weight(im.fit.weight() * 2.0);
      }
      if (!accepted) {  // fall back to the plain stretched spline when it is free
        im.q = start_q;
        im.snap_ground();
        if (im.first_collision(im.q, im.ctx.dt) >= 0.0) {
          out.refine_ms = ms_since(t_refine);
          out.collision_free = false;
          out.message = "refined trajectory collides";
          return finish(OptimizeStatus::Infeasible);
        }
        last = RunEnd::Converged;
      }
      rep = UniformBspline(im.q, im.ctx.dt)
                .check_feasibility(v_max, a_max, params_.feasibility_tolerance, params_.velocity_check);
    }
  }
  out.refine_ms = ms_since(t_refine);
  out.feasible = rep.feasible;
  if (!rep.feasible) {
    out.message = "velocity/acceleration above the limits after " + std::to_string(out.refine_rounds) +
                  " re-allocations (max |v| " + std::to_string(rep.max_vel) + ", max |a| " +
                  std::to_string(rep.max_acc) + ")";
    return finish(OptimizeStatus::Infeasible);
  }
  return finish(last == RunEnd::MaxIterations ? OptimizeStatus::MaxIterations : OptimizeStatus::Converged);
}

}  // namespace henav::plan
