// "astar": HDF-style geometric grid A* with an aerial (height) penalty and no optimisation
// (include/henav/plan/baselines.hpp, docs/baselines.md).
//
// Lattice: 26-connected, `step` apart, aligned to the start in x/y and to the ground height in z
// (layer 0 is the floor: ground nodes). A node is free when the robot's footprint box (any yaw)
// at it meets no occupied map cell (near the start: the body itself). Memory: the node arrays
// and the heap grow to the largest box seen and are reused (generation stamps, no clearing).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <sstream>
#include <vector>

#include "baseline_common.hpp"
#include "henav/core/error.hpp"
#include "henav/plan/baselines.hpp"

namespace henav::plan {
namespace {

using namespace baseline_detail;

class AstarPlanner final : public LocalPlanner {
 public:
  explicit AstarPlanner(const AstarPlannerParams& p) : P_(p) {}
  std::string_view name() const override { return "astar"; }
  PlanResult plan(const PlanningProblem& problem, const Termination& termination, double start_time) override;

 private:
  struct Entry {
    double f;
    std::int32_t node;
    bool operator<(const Entry& o) const { return f > o.f; }  // min-heap
  };
  enum : std::uint8_t { kSeen = 1, kClosed = 2, kKnown = 4, kBlocked = 8 };

  AstarPlannerParams P_;
  std::vector<double> g_;
  std::vector<std::int32_t> parent_;
  std::vector<std::uint32_t> stamp_;
  std::vector<std::uint8_t> flags_;
  std::vector<Entry> open_;  // binary heap (std::push_heap with Entry::operator<: min f on top)
  std::uint32_t generation_ = 0;
};

PlanResult AstarPlanner::plan(const PlanningProblem& problem, const Termination& termination, double start_time) {
  const auto t_start = Clock::now();
  PlanResult out;
  out.optimize.status = OptimizeStatus::InvalidInput;  // no optimisation stage
  out.optimize.message = "astar has no optimisation stage";
  auto finish = [&](PlanStatus st, std::string msg) -> PlanResult {
    out.status = st;
    out.message = std::move(msg);
    out.timings.total_ms = ms_since(t_start);
    return std::move(out);
  };
  if (Status s = problem.validate(); !s) return finish(PlanStatus::InvalidInput, s.message());
  if (!std::isfinite(start_time)) return finish(PlanStatus::InvalidInput, "start_time is not finite");
  if (termination.cancelled()) return finish(PlanStatus::Cancelled, "cancelled before the search");
  if (termination.timed_out()) return finish(PlanStatus::Timeout, "deadline passed before the search");
  try {
    const map::OccupancyQuery& m = *problem.map;
    const double ground_z = P_.floor_height + problem.body.half_height();
    const GroundJudge judge{ground_z, P_.ground_judge.threshold, P_.ground_judge.hysteresis};
    const int K = P_.body.map_inflation_cells;
    const RobotBody check_body = grown_body(problem.body, P_.body.body_margin);
    const double res = m.resolution() > 0.0 ? m.resolution() : 0.1;
    const double check_dt = P_.body.collision_check_dt > 0.0 ? P_.body.collision_check_dt : 0.25 * res / problem.limits.max_vel;
    const double yaw0 = problem.start.yaw.value_or(0.0);
    Eigen::Vector3d start = problem.start.p;
    if (problem.start.mode == Mode::Ground) start.z() = ground_z;
    if (body_collides(m, check_body, start, yaw0, K)) return finish(PlanStatus::StartInCollision, "the body at the start overlaps the map");
    const Mode goal_mode = problem.goal.mode ? *problem.goal.mode : judge.classify(problem.goal.p.z());
    Eigen::Vector3d goal = problem.goal.p;
    if (goal_mode == Mode::Ground) goal.z() = ground_z;
    CspaceMap cs_tight(m, problem.body, P_.body.body_margin, K);
    const Aabb bounds = m.bounds();
    if (bounds.contains(goal) && cs_tight.is_occupied_inflated(goal))
      return finish(PlanStatus::GoalInCollision, "the body at the goal overlaps the map");
    if ((goal - start).norm() <= std::min(problem.goal.tolerance, 0.05) || (goal - start).norm() < 1e-3) {
      out.trajectory = Trajectory::stop_at(start, problem.start.mode, start_time, yaw0);
      return finish(PlanStatus::Success, "start at the goal: hold the start");
    }
    cs_tight.set_relax(start, P_.start_relax_radius, yaw0);
    // The search and the shortcut keep `clearance` more than the final check needs (room for the
    // spline); near the start the body itself, as in the tight map.
    CspaceMap cs_clear(m, problem.body, P_.body.body_margin + P_.clearance, K);
    cs_clear.set_relax(start, P_.start_relax_radius, yaw0);

    // ---- the box and the lattice ----
    const auto t_fe = Clock::now();
    const double h = P_.step;
    Eigen::Vector3d lo = start.cwiseMin(goal).array() - P_.margin, hi = start.cwiseMax(goal).array() + P_.margin;
    lo = lo.cwiseMax(bounds.min);
    hi = hi.cwiseMin(bounds.max);
    Eigen::Vector3d o;
    int n[3];
    for (int a = 0; a < 2; ++a) {
      o[a] = start[a] - h * std::floor((start[a] - lo[a]) / h + 1e-9);
      n[a] = static_cast<int>(std::floor((hi[a] - o[a]) / h + 1e-9)) + 1;
    }
    o.z() = ground_z;
    n[2] = static_cast<int>(std::floor((bounds.max.z() - ground_z) / h + 1e-9)) + 1;
    if (n[0] < 1 || n[1] < 1 || n[2] < 1) return finish(PlanStatus::GoalUnreachable, "empty search box");
    const std::size_t N = static_cast<std::size_t>(n[0]) * static_cast<std::size_t>(n[1]) * static_cast<std::size_t>(n[2]);
    if (N > P_.max_nodes) return finish(PlanStatus::PoolExhausted, "the search box needs more than max_nodes nodes");
    if (g_.size() < N) {
      g_.resize(N);
      parent_.resize(N);
      stamp_.assign(N, 0);
      flags_.resize(N);
      generation_ = 0;
    }
    auto idx = [&](int i, int j, int k) {
      return static_cast<std::int32_t>((static_cast<std::size_t>(k) * n[1] + j) * n[0] + i);
    };
    auto pos = [&](std::int32_t id) {
      const std::size_t u = static_cast<std::size_t>(id);
      const int i = static_cast<int>(u % n[0]), j = static_cast<int>((u / n[0]) % n[1]),
                k = static_cast<int>(u / (static_cast<std::size_t>(n[0]) * n[1]));
      return Eigen::Vector3d(o.x() + i * h, o.y() + j * h, o.z() + k * h);
    };
    auto touch = [&](std::int32_t id) {
      const std::size_t u = static_cast<std::size_t>(id);
      if (stamp_[u] != generation_) {
        stamp_[u] = generation_;
        flags_[u] = 0;
        g_[u] = 1e300;
        parent_[u] = -1;
      }
    };
    const CspaceMap* csp = &cs_clear;
    auto blocked = [&](std::int32_t id) {
      touch(id);
      std::uint8_t& f = flags_[static_cast<std::size_t>(id)];
      if (!(f & kKnown)) {
        f |= kKnown;
        if (csp->is_occupied_inflated(pos(id))) f |= kBlocked;
      }
      return (f & kBlocked) != 0;
    };
    auto nearest = [&](const Eigen::Vector3d& p, int* ijk) {
      for (int a = 0; a < 3; ++a) ijk[a] = std::clamp(static_cast<int>(std::lround((p[a] - o[a]) / h)), 0, n[a] - 1);
    };
    auto penalty = [&](double z) {
      const double rel = z - ground_z;
      if (judge.classify(z) != Mode::Aerial) return 0.0;
      return P_.aerial_weight + P_.aerial_penalty * rel / P_.barrier_max;
    };
    int s_ijk[3], g_ijk[3];
    nearest(start, s_ijk);
    nearest(goal, g_ijk);
    const std::int32_t s_id = idx(s_ijk[0], s_ijk[1], s_ijk[2]);
    const std::int32_t g_id0 = idx(g_ijk[0], g_ijk[1], g_ijk[2]);
    if ((pos(g_id0) - goal).norm() > 2.0 * h) return finish(PlanStatus::GoalUnreachable, "the goal is outside the searchable map");
    const Termination term = termination.tightened(P_.max_search_ms);
    std::vector<Entry>& open = open_;
    bool found = false;
    std::size_t expansions = 0;
    std::int32_t g_id = g_id0;
    PlanStatus stop = PlanStatus::GoalUnreachable;
    std::string stop_msg;
    // Pass 0 with the clearance, pass 1 (only when pass 0 found nothing) without.
    const int passes = P_.clearance > 0.0 ? 2 : 1;
    for (int pass = 0; pass < passes && !found; ++pass) {
      csp = pass + 1 < passes ? &cs_clear : &cs_tight;
      if (++generation_ == 0) {
        std::fill(stamp_.begin(), stamp_.end(), 0u);
        generation_ = 1;
      }
      stop = PlanStatus::GoalUnreachable;
      stop_msg.clear();
      g_id = g_id0;
      if (blocked(g_id)) {  // a free lattice node next to the goal
        std::int32_t best = -1;
        double bd = 1e300;
        for (int dk = -2; dk <= 2; ++dk)
          for (int dj = -2; dj <= 2; ++dj)
            for (int di = -2; di <= 2; ++di) {
              const int i = g_ijk[0] + di, j = g_ijk[1] + dj, k = g_ijk[2] + dk;
              if (i < 0 || j < 0 || k < 0 || i >= n[0] || j >= n[1] || k >= n[2]) continue;
              const std::int32_t c = idx(i, j, k);
              const double d = (pos(c) - goal).norm();
              if (!blocked(c) && d < bd) {
                bd = d;
                best = c;
              }
            }
        if (best < 0) {
          stop = PlanStatus::GoalInCollision;
          stop_msg = "no free lattice node next to the goal";
          continue;
        }
        g_id = best;
      }
      const Eigen::Vector3d gp = pos(g_id);
      auto heur = [&](const Eigen::Vector3d& p) { return P_.tie_breaker * (p - gp).norm(); };
      open.clear();
      auto push = [&](const Entry& en) {
        open.push_back(en);
        std::push_heap(open.begin(), open.end());
      };
      touch(s_id);
      g_[static_cast<std::size_t>(s_id)] = 0.0;
      flags_[static_cast<std::size_t>(s_id)] |= kSeen | kKnown;  // the start node is allowed
      flags_[static_cast<std::size_t>(s_id)] &= static_cast<std::uint8_t>(~kBlocked);
      push({heur(pos(s_id)), s_id});
      bool interrupted = false;
      while (!open.empty()) {
        std::pop_heap(open.begin(), open.end());
        const Entry e = open.back();
        open.pop_back();
        const std::size_t u = static_cast<std::size_t>(e.node);
        if (flags_[u] & kClosed) continue;
        flags_[u] |= kClosed;
        if (e.node == g_id) {
          found = true;
          break;
        }
        if ((++expansions & 255u) == 0 && term.expired()) {
          stop = termination.cancelled() ? PlanStatus::Cancelled : PlanStatus::Timeout;
          interrupted = true;
          break;
        }
        const Eigen::Vector3d pu = pos(e.node);
        const int ui = static_cast<int>(u % n[0]), uj = static_cast<int>((u / n[0]) % n[1]),
                  uk = static_cast<int>(u / (static_cast<std::size_t>(n[0]) * n[1]));
        const double pen_u = penalty(pu.z());
        for (int dk = -1; dk <= 1; ++dk)
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
              if (!di && !dj && !dk) continue;
              const int i = ui + di, j = uj + dj, k = uk + dk;
              if (i < 0 || j < 0 || k < 0 || i >= n[0] || j >= n[1] || k >= n[2]) continue;
              const std::int32_t c = idx(i, j, k);
              if (blocked(c)) continue;
              const std::size_t cu = static_cast<std::size_t>(c);
              if (flags_[cu] & kClosed) continue;
              const double len = h * std::sqrt(static_cast<double>(di * di + dj * dj + dk * dk));
              const double z = o.z() + k * h;
              const double pen_c = penalty(z);
              const double g = P_.accumulate_penalty ? g_[u] + len * (1.0 + pen_c) : g_[u] - pen_u + len + pen_c;
              if (g < g_[cu]) {
                g_[cu] = g;
                parent_[cu] = e.node;
                flags_[cu] |= kSeen;
                push({g + heur(pos(c)), c});
              }
            }
      }
      if (interrupted) break;
    }
    out.search.expansions = expansions;
    out.search.time_ms = ms_since(t_fe);
    out.timings.front_end_ms = out.search.time_ms;
    if (!found) {
      if (stop == PlanStatus::GoalInCollision) return finish(stop, stop_msg);
      std::ostringstream s;
      s << (stop == PlanStatus::GoalUnreachable ? "grid A*: open set empty" : "grid A*: stopped") << " after " << expansions
        << " expansions";
      return finish(stop, s.str());
    }
    const CspaceMap& cs = *csp;
    out.search.best_cost = g_[static_cast<std::size_t>(g_id)];
    out.front_end_reached_goal = true;
    std::vector<Eigen::Vector3d> path;
    for (std::int32_t c = g_id; c >= 0; c = parent_[static_cast<std::size_t>(c)]) path.push_back(pos(c));
    std::reverse(path.begin(), path.end());
    if ((path.front() - start).norm() > 1e-9) path.insert(path.begin(), start);
    if ((path.back() - goal).norm() > 1e-9 && !cs.ray_blocked(path.back(), goal, true)) path.push_back(goal);
    out.search.nodes_allocated = path.size();

    // ---- shortcut within mode runs, then the time parameterisation ----
    const auto t_fit = Clock::now();
    auto on_ground = [&](const Eigen::Vector3d& p) { return std::abs(p.z() - ground_z) < 1e-6; };
    if (P_.shortcut) {
      path = shortcut_path(path, 0.5 * res, [&](const Eigen::Vector3d& p) { return cs.is_occupied_inflated(p); }, on_ground);
    }
    double cruise = P_.cruise_speed, accel = P_.accel, corner_dv = P_.corner_speed_change;
    // Knots dense enough (<= 0.15 m apart at cruise) that the spline follows the path's corners.
    double ts_max = std::min(0.4 / problem.limits.max_vel * 1.2, 0.15 / (cruise * problem.limits.max_vel));
    std::string why;
    for (int attempt = 0; attempt < P_.max_refits; ++attempt) {
      if (term.expired()) return finish(termination.cancelled() ? PlanStatus::Cancelled : PlanStatus::Timeout, "stopped in the fit");
      PolylineProfileOptions prof;
      prof.corner_dv = corner_dv;
      prof.absorb_start_velocity = corner_dv > 0.0;
      const PolylineFit f = fit_polyline(path, problem.start.v, problem.start.a, cruise * problem.limits.max_vel,
                                         accel * problem.limits.max_acc, ts_max, 7, prof);
      Eigen::MatrixXd q = f.q;
      std::vector<Mode> modes = classify_modes(q, judge);
      hold_floor(q, modes, ground_z);
      const UniformBspline sp = reallocate_until_feasible(UniformBspline(q, f.ts), f.bd, problem.limits,
                                                          P_.feasibility_tolerance, 3, modes, ground_z);
      Trajectory tr(sp, modes, start_time, judge, problem.start.yaw, P_.yaw);
      bool over_limits = false;
      if (trajectory_usable(tr, m, check_body, problem.limits, P_.feasibility_tolerance, check_dt, K, 1.0, &why,
                            &over_limits)) {
        out.trajectory = std::move(tr);
        out.timings.refine_ms = ms_since(t_fit);
        std::ostringstream s;
        s << "grid A* path (" << path.size() << " points after shortcut), fit " << attempt + 1;
        return finish(PlanStatus::Success, s.str());
      }
      // Over the limits: slower. Cutting a corner: slower and denser (the older rule: both, always).
      if (!over_limits || corner_dv <= 0.0) ts_max /= 1.5;
      cruise *= 0.75;
      corner_dv *= 0.75;
      if (over_limits && P_.corner_speed_change > 0.0) accel *= 0.75;
    }
    out.timings.refine_ms = ms_since(t_fit);
    return finish(PlanStatus::OptimizerFailed, "no usable time-parameterisation of the A* path: " + why);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    return finish(PlanStatus::OptimizerFailed, std::string("internal error: ") + e.what());
  }
}

}  // namespace

std::unique_ptr<LocalPlanner> make_astar_planner(const AstarPlannerParams& params) {
  if (Status s = params.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message());
  return std::make_unique<AstarPlanner>(params);
}

}  // namespace henav::plan
