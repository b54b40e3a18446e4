#include "henav/plan/replanner.hpp"
#include "henav/plan/detail/body_clearance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <utility>

#include "henav/core/error.hpp"

namespace henav::plan {

std::string_view to_string(ReplanState state) noexcept {
  switch (state) {
    case ReplanState::Init: return "INIT";
    case ReplanState::WaitTarget: return "WAIT_TARGET";
    case ReplanState::GenNewTraj: return "GEN_NEW_TRAJ";
    case ReplanState::ReplanTraj: return "REPLAN_TRAJ";
    case ReplanState::ExecTraj: return "EXEC_TRAJ";
    case ReplanState::EmergencyStop: return "EMERGENCY_STOP";
  }
  return "UNKNOWN";
}

Status ReplannerParams::validate() const {
  if (Status s = planner.validate(); !s) return Status::failure("ReplannerParams.planner: " + s.message());
  if (Status s = limits.validate(); !s) return Status::failure("ReplannerParams.limits: " + s.message());
  if (Status s = body.validate(); !s) return Status::failure("ReplannerParams.body: " + s.message());
  const double pos[] = {replan_distance, no_replan_distance, planning_horizon, safety_period, stop_speed, goal_tolerance};
  const char* names[] = {"replan_distance", "no_replan_distance", "planning_horizon", "safety_period", "stop_speed",
                         "goal_tolerance"};
  for (int i = 0; i < 6; ++i)
    if (!(std::isfinite(pos[i]) && pos[i] > 0.0))
      return Status::failure(std::string("ReplannerParams.") + names[i] + " must be finite and > 0");
  if (!(std::isfinite(emergency_time) && emergency_time >= 0.0))
    return Status::failure("ReplannerParams.emergency_time must be finite and >= 0");
  if (!(std::isfinite(plan_time_limit_ms) && plan_time_limit_ms >= 0.0))
    return Status::failure("ReplannerParams.plan_time_limit_ms must be finite and >= 0");
  if (!(std::isfinite(min_target_distance) && min_target_distance >= 0.0))
    return Status::failure("ReplannerParams.min_target_distance must be finite and >= 0");
  if (!(std::isfinite(retry_interval) && retry_interval >= 0.0 && std::isfinite(max_retry_interval) &&
        max_retry_interval >= retry_interval))
    return Status::failure("ReplannerParams.retry_interval must be finite and >= 0, max_retry_interval >= it");
  if (geofence && !(geofence->min.allFinite() && geofence->max.allFinite() &&
                    (geofence->min.array() < geofence->max.array()).all()))
    return Status::failure("ReplannerParams.geofence: min and max must be finite with min < max");
  return Status::ok();
}

namespace {
const ReplannerParams& checked(const ReplannerParams& p) {
  if (Status s = p.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message());
  return p;
}
}  // namespace

// The map with the cells around a blocked start cleared (ours). When the body at the robot's
// own position overlaps the inflated map (a cell seen close by, inflated onto it), every planner
// answers StartInCollision and the robot would hover there until the timeout. The robot is at
// that position, so planning and the safety check treat the box around it as free until the
// robot has left it; outside the box the map is unchanged.
class EscapeMap final : public map::OccupancyQuery {
 public:
  EscapeMap(const map::OccupancyQuery& m, const Aabb& box) : m_(m), box_(box) {}
  double resolution() const override { return m_.resolution(); }
  Aabb bounds() const override { return m_.bounds(); }
  map::CellState state(const Eigen::Vector3d& p, map::Predictions pr = map::Predictions::Include) const override {
    const map::CellState s = m_.state(p, pr);
    return s == map::CellState::Occupied && box_.contains(p) ? map::CellState::Free : s;
  }
  bool is_occupied_inflated(const Eigen::Vector3d& p, map::Predictions pr = map::Predictions::Include) const override {
    return !box_.contains(p) && m_.is_occupied_inflated(p, pr);
  }
  bool ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                   map::Predictions pr = map::Predictions::Include, Eigen::Vector3d* hit = nullptr) const override {
    // Quarter-cell steps, skipping the box (rays are short: the optimiser's and the targets').
    const double len = (to - from).norm();
    const int n = std::max(1, static_cast<int>(std::ceil(len / (0.25 * resolution()))));
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector3d q = from + (to - from) * (static_cast<double>(i) / n);
      if (box_.contains(q)) continue;
      if (inflated ? m_.is_occupied_inflated(q, pr) : m_.state(q, pr) == map::CellState::Occupied) {
        if (hit) *hit = q;
        return true;
      }
    }
    return false;
  }

 private:
  const map::OccupancyQuery& m_;
  Aabb box_;
};

// The map inside a geofence: outside it every cell is Occupied (and inflated), and the bounds
// are clipped to it in x and y, so searches do not even look there.
class FencedMap final : public map::OccupancyQuery {
 public:
  FencedMap(const map::OccupancyQuery& m, const Geofence& fence) : m_(m), fence_(fence) {}
  double resolution() const override { return m_.resolution(); }
  Aabb bounds() const override {
    Aabb b = m_.bounds();
    const Eigen::Vector2d lo = b.min.head<2>().cwiseMax(fence_.min), hi = b.max.head<2>().cwiseMin(fence_.max);
    if ((lo.array() < hi.array()).all()) {  // else (robot far outside): the map's own bounds
      b.min.head<2>() = lo;
      b.max.head<2>() = hi;
    }
    return b;
  }
  map::CellState state(const Eigen::Vector3d& p, map::Predictions pr = map::Predictions::Include) const override {
    return fence_.contains(p) ? m_.state(p, pr) : map::CellState::Occupied;
  }
  bool is_occupied_inflated(const Eigen::Vector3d& p, map::Predictions pr = map::Predictions::Include) const override {
    return !fence_.contains(p) || m_.is_occupied_inflated(p, pr);
  }
  bool ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                   map::Predictions pr = map::Predictions::Include, Eigen::Vector3d* hit = nullptr) const override {
    if (!fence_.contains(from)) {
      if (hit) *hit = from;
      return true;
    }
    if (fence_.contains(to)) return m_.ray_blocked(from, to, inflated, pr, hit);  // the fence is convex
    // Where the segment leaves the fence (slab test in x and y); the map decides before that.
    double t_exit = 1.0;
    for (int a = 0; a < 2; ++a) {
      const double d = to[a] - from[a];
      if (d > 0.0) t_exit = std::min(t_exit, (fence_.max[a] - from[a]) / d);
      if (d < 0.0) t_exit = std::min(t_exit, (fence_.min[a] - from[a]) / d);
    }
    const Eigen::Vector3d exit = from + (to - from) * std::clamp(t_exit, 0.0, 1.0);
    if (m_.ray_blocked(from, exit, inflated, pr, hit)) return true;
    if (hit) *hit = exit;
    return true;
  }

 private:
  const map::OccupancyQuery& m_;
  Geofence fence_;
};

PlanAttempt describe_plan(int stage, const State& start, const Goal& target, const PlanResult& r, double now) {
  PlanAttempt a;
  a.stage = stage;
  a.start = start;
  a.target = target;
  a.status = r.status;
  a.message = r.message;
  a.timings = r.timings;
  a.expansions = r.search.expansions;
  if (r.trajectory.empty()) return a;
  const double t1 = r.trajectory.end_time();
  a.duration = std::max(0.0, t1 - now);
  a.end = r.trajectory.sample(t1).p;
  a.extent = {a.end, a.end};
  constexpr double kStep = 0.05;
  for (double t = now; t < t1; t += kStep) {
    const Setpoint sp = r.trajectory.sample(t);
    a.extent.min = a.extent.min.cwiseMin(sp.p);
    a.extent.max = a.extent.max.cwiseMax(sp.p);
    if (sp.mode == Mode::Aerial) a.fly_time += std::min(kStep, t1 - t);
  }
  return a;
}

struct Replanner::Impl {
  Impl(const ReplannerParams& p, std::unique_ptr<LocalPlanner> pl)
      : params(p), planner(pl ? std::move(pl) : std::make_unique<AgPlanner>(p.planner)), rng(p.seed) {}

  ReplannerParams params;
  std::unique_ptr<LocalPlanner> planner;
  std::mt19937_64 rng;
  ReplanState state = ReplanState::Init;
  std::optional<Goal> goal;
  bool goal_is_new = false;
  Eigen::Vector3d guide_start = Eigen::Vector3d::Zero();
  Trajectory traj;
  bool has_traj = false;
  Eigen::Vector3d traj_start = Eigen::Vector3d::Zero();
  State last_odom;
  double last_safety = -1e300;
  int consecutive_failures = 0;
  static constexpr double kNoWait = std::numeric_limits<double>::lowest();
  double next_attempt = kNoWait;  // GenNewTraj waits until then after failures (retry backoff)
  bool reached = false;
  ReplannerStats stats;
  PlanStatus last_status = PlanStatus::InvalidInput;
  PlanTimings last_timings;

  double ground_z() const { return params.planner.front_end.floor_height + params.body.half_height(); }
  GroundJudge judge() const {
    return {ground_z(), params.planner.ground_judge.threshold, params.planner.ground_judge.hysteresis};
  }
  Mode goal_mode() const { return goal->mode ? *goal->mode : judge().classify(goal->p.z()); }
  Eigen::Vector3d goal_position() const {
    Eigen::Vector3d g = goal->p;
    if (goal_mode() == Mode::Ground) g.z() = ground_z();
    return g;
  }

  // Body test for targets, as conservative as the front end's goal check (HybridAStar's
  // point_free): the footprint radius of the body grown by body_margin, squared, the half height grown by
  // body_margin, any yaw. A target this accepts is not refused as GoalInCollision.
  bool target_blocked(const map::OccupancyQuery& m, const Eigen::Vector3d& p) const {
    const double margin = params.planner.front_end.body_margin;
    const double r = detail::body_reach(params.body, margin).x();  // the front end's reach
    RobotBody b = params.body;
    b.shape = RobotBody::Shape::Box;
    // + 2 mm: body_collides shrinks the box by 1 mm; the front end rounds outward.
    b.box_size = Eigen::Vector3d(2.0 * r + 2e-3, 2.0 * r + 2e-3, 2.0 * (params.body.half_height() + margin) + 2e-3);
    return body_collides(m, b, p, 0.0, params.planner.front_end.map_inflation_cells);
  }

  // The goal itself when the body fits there; else the nearest point that fits (rings of 5 cm
  // up to max_goal_shift, each starting toward `from`), so the planner is never asked for a goal
  // it refuses. Falls back to the goal (the planner then reports GoalInCollision).
  Eigen::Vector3d reachable_goal(const map::OccupancyQuery& m, const Eigen::Vector3d& from) const {
    const Eigen::Vector3d g = goal_position();
    if (!target_blocked(m, g)) return g;
    Eigen::Vector3d d = from - g;
    d.z() = 0.0;
    const double a0 = d.norm() > 1e-9 ? std::atan2(d.y(), d.x()) : 0.0;
    constexpr double kPi = 3.14159265358979323846;
    for (double rad = 0.05; rad <= kMaxGoalShift + 1e-9; rad += 0.05) {
      const int n = std::max(8, static_cast<int>(std::ceil(2.0 * kPi * rad / 0.05)));
      for (int k = 0; k < n; ++k) {
        // 0, +1, -1, +2, -2, ... steps around the ring from the direction toward `from`.
        const int j = (k + 1) / 2 * (k % 2 == 1 ? 1 : -1);
        const double a = a0 + 2.0 * kPi * j / n;
        const Eigen::Vector3d c = g + rad * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
        if (!target_blocked(m, c)) return c;
      }
    }
    return g;
  }
  static constexpr double kMaxGoalShift = 1.0;  // m

  // A target shifted off a blocked goal keeps "within the target's tolerance" inside "within the
  // goal's tolerance" where it can (at least 5 cm).
  void shrink_tolerance(Goal* target) const {
    const double shift = (target->p - goal_position()).norm();
    if (shift > 1e-9) target->tolerance = std::max(0.05, goal->tolerance - shift);
  }

  // Point of the guide line (guide_start -> goal) at `horizon` from p, or the goal. Where the
  // body does not fit there, the first point past it along the line that fits (the front end
  // stops at its horizon, so a target beyond the obstacle costs nothing; pulling it back made
  // every plan stop, and land, in front of the obstacle, and a robot that had landed there found
  // only blocked targets up to itself and stayed); the goal when none does. Moved back toward
  // the robot only when the goal itself is blocked past the horizon.
  Goal local_target(const map::OccupancyQuery& m, const Eigen::Vector3d& p, double horizon) const {
    Goal out = *goal;
    const Eigen::Vector3d a = guide_start, b = goal_position();
    const double len = (b - a).norm();
    if (len < 1e-9 || (b - p).norm() <= horizon) {
      // Near the goal the local target is the goal itself (or the nearest point the body fits).
      out.p = reachable_goal(m, p);
      out.mode = goal_mode();
      shrink_tolerance(&out);
      return out;
    }
    const Eigen::Vector3d u = (b - a) / len;
    const double s0 = std::clamp((p - a).dot(u), 0.0, len);
    double s = s0;
    for (; s < len; s += 0.05)
      if ((a + u * s - p).norm() >= horizon) break;
    if (s >= len) {
      out.p = reachable_goal(m, p);
      out.mode = goal_mode();
      shrink_tolerance(&out);
      return out;
    }
    const auto on_line = [&](double at) {
      Eigen::Vector3d q = a + u * at;
      if (judge().classify(q.z()) == Mode::Ground) q.z() = ground_z();
      return q;
    };
    Eigen::Vector3d t = on_line(s);
    if (target_blocked(m, t)) {
      double f = s;
      while (f < len && target_blocked(m, on_line(f))) f += 0.1;
      if (f < len) {
        t = on_line(f);
      } else if (!target_blocked(m, b)) {
        out.p = reachable_goal(m, p);
        out.mode = goal_mode();
        shrink_tolerance(&out);
        return out;
      }
    }
    const Mode mode = judge().classify(t.z());  // of the point chosen on the line (ground ones snapped)
    while (target_blocked(m, t) && (t - p).norm() > params.min_target_distance + 0.1) t -= 0.1 * u;
    out.p = t;
    out.mode = mode;
    if (!(out.tolerance > 0.0)) out.tolerance = params.goal_tolerance;
    return out;
  }

  // See EscapeMap: the box the body at p covers in the front end's check, plus one cell for the
  // inflation's rounding; never below the floor (the floor stays solid).
  std::optional<Aabb> escape;
  Aabb escape_box(const Eigen::Vector3d& p) const {
    const double res = params.planner.front_end.resolution;
    const Eigen::Vector3d half =
        detail::body_reach(params.body, params.planner.front_end.body_margin) + Eigen::Vector3d::Constant(res);
    Aabb b{p - half, p + half};
    b.min.z() = std::max(b.min.z(), params.planner.front_end.floor_height + 1e-6);
    return b;
  }

  PlanResult plan_once(const State& start, const Goal& target, const map::OccupancyQuery& m, double now) {
    if (escape) return plan_once_on(start, target, EscapeMap(m, *escape), now);
    PlanResult r = plan_once_on(start, target, m, now);
    if (r.status != PlanStatus::StartInCollision) return r;
    escape = escape_box(start.p);
    ++stats.escapes;
    return plan_once_on(start, target, EscapeMap(m, *escape), now);
  }

  PlanResult plan_once_on(const State& start, const Goal& target, const map::OccupancyQuery& m, double now) {
    PlanningProblem pb;
    pb.start = start;
    pb.goal = target;
    pb.limits = params.limits;
    pb.body = params.body;
    pb.map = &m;
    const Termination term =
        params.plan_time_limit_ms > 0.0 ? Termination::after(params.plan_time_limit_ms) : Termination::never();
    ++stats.plan_calls;
    if (params.on_plan) params.on_plan(pb, now);
    PlanResult r = planner->plan(pb, term, now);
    last_status = r.status;
    last_timings = r.timings;
    return r;
  }

  // The three-stage fallback. Adopts the first usable trajectory. Returns whether one was found.
  bool plan_with_fallback(const State& start, const map::OccupancyQuery& m, double now, ReplanStep* step) {
    step->planned = true;
    for (int stage = 0; stage < 3; ++stage) {
      Goal target = local_target(m, start.p, stage == 1 ? 0.5 * params.planning_horizon : params.planning_horizon);
      if (stage == 2) {
        const Eigen::Vector3d d = target.p - start.p;
        Eigen::Vector3d side(-d.y(), d.x(), 0.0);
        if (side.norm() < 1e-9) continue;
        side.normalize();
        const double scale = -0.978 / (consecutive_failures + 1 + 0.989) + 0.989;
        std::uniform_real_distribution<double> U(-1.0, 1.0);
        Eigen::Vector3d t = target.p + side * (U(rng) * 0.4 * d.norm() * scale);
        if (target_blocked(m, t)) continue;
        target.p = t;
        target.mode = judge().classify(t.z());
      }
      if ((target.p - start.p).norm() < params.min_target_distance) {
        step->message = "local target closer than min_target_distance";
        continue;
      }
      PlanResult r = plan_once(start, target, m, now);
      step->last_status = r.status;
      step->timings = r.timings;
      step->message = r.message;
      step->attempts.push_back(describe_plan(stage, start, target, r, now));
      if (has_path(r.status) && !r.trajectory.empty()) {
        step->attempts.back().adopted = true;
        traj = std::move(r.trajectory);
        has_traj = true;
        traj_start = traj.sample(now).p;
        consecutive_failures = 0;
        next_attempt = kNoWait;
        step->replanned = true;
        last_safety = now;
        return true;
      }
    }
    ++consecutive_failures;
    ++stats.failures;
    const int doublings = std::min(consecutive_failures - 1, 30);
    next_attempt = now + std::min(params.max_retry_interval, params.retry_interval * std::ldexp(1.0, doublings));
    return false;
  }

  // Whether the retry backoff skips planning in this update (counted as deferred).
  bool backing_off(double now, ReplanStep* step) {
    if (now >= next_attempt) return false;
    ++stats.deferred;
    step->message = "waiting to retry after a failed plan";
    return true;
  }

  void emergency_stop(const State& odom, double now) {
    Eigen::Vector3d p = odom.p;
    const double yaw = has_traj ? traj.sample(now).yaw : odom.yaw.value_or(0.0);
    traj = Trajectory::stop_at(p, odom.mode, now, yaw);
    has_traj = true;
    traj_start = p;
    ++stats.emergency_stops;
    state = ReplanState::EmergencyStop;
  }

  State state_from_trajectory(double now) const { return to_state(traj.sample(now)); }
};

Replanner::Replanner(const ReplannerParams& params) : impl_(std::make_unique<Impl>(checked(params), nullptr)) {}
Replanner::Replanner(const ReplannerParams& params, std::unique_ptr<LocalPlanner> planner)
    : impl_(std::make_unique<Impl>(checked(params), std::move(planner))) {}
Replanner::~Replanner() = default;
Replanner::Replanner(Replanner&&) noexcept = default;
Replanner& Replanner::operator=(Replanner&&) noexcept = default;

Status Replanner::set_goal(const Goal& goal) {
  if (!goal.p.allFinite()) return Status::failure("goal.p must be finite");
  if (!(std::isfinite(goal.tolerance) && goal.tolerance >= 0.0)) return Status::failure("goal.tolerance must be finite and >= 0");
  Goal g = goal;
  if (!(g.tolerance > 0.0)) g.tolerance = impl_->params.goal_tolerance;
  impl_->goal = g;
  impl_->goal_is_new = true;
  impl_->reached = false;
  return Status::ok();
}

ReplanStep Replanner::update(double now, const State& odom, const map::OccupancyQuery& unfenced) {
  Impl& I = *impl_;
  const std::optional<FencedMap> fenced =
      I.params.geofence ? std::optional<FencedMap>(std::in_place, unfenced, *I.params.geofence) : std::nullopt;
  const map::OccupancyQuery& map = fenced ? static_cast<const map::OccupancyQuery&>(*fenced) : unfenced;

  ReplanStep step;
  step.last_status = I.last_status;
  step.timings = I.last_timings;
  if (!std::isfinite(now) || !odom.p.allFinite() || !odom.v.allFinite()) {
    step.state = I.state;
    step.last_status = PlanStatus::InvalidInput;
    step.message = "update: time or odometry is not finite";
    return step;
  }
  I.last_odom = odom;
  if (I.escape && !I.escape->contains(odom.p)) I.escape.reset();  // left the escape box
  if (I.state == ReplanState::Init) I.state = ReplanState::WaitTarget;
  if (I.goal_is_new && I.goal) {
    I.goal_is_new = false;
    I.next_attempt = Impl::kNoWait;
    I.guide_start = odom.p;
    if (odom.mode == Mode::Ground) I.guide_start.z() = I.ground_z();
    I.state = I.state == ReplanState::EmergencyStop ? ReplanState::EmergencyStop : ReplanState::GenNewTraj;
    if (I.has_traj && I.state != ReplanState::EmergencyStop && now < I.traj.end_time()) I.state = ReplanState::ReplanTraj;
  }

  // Up to a few transitions per update (a state change that needs work does it now).
  for (int pass = 0; pass < 3; ++pass) {
    const ReplanState before = I.state;
    switch (I.state) {
      case ReplanState::Init:
      case ReplanState::WaitTarget:
        break;
      case ReplanState::GenNewTraj: {
        if (I.backing_off(now, &step)) break;
        State start = odom;
        start.a.setZero();
        if (I.plan_with_fallback(start, map, now, &step)) {
          ++I.stats.new_trajectories;
          I.state = ReplanState::ExecTraj;
        }
        break;
      }
      case ReplanState::ReplanTraj: {
        if (!I.has_traj || now > I.traj.end_time()) {
          I.state = ReplanState::GenNewTraj;
          break;
        }
        if (I.backing_off(now, &step)) break;  // the current trajectory runs on; the safety check still runs
        if (I.plan_with_fallback(I.state_from_trajectory(now), map, now, &step)) {
          ++I.stats.replans;
          I.state = ReplanState::ExecTraj;
        }
        break;
      }
      case ReplanState::ExecTraj: {
        const Setpoint sp = I.traj.sample(now);
        const Eigen::Vector3d g = I.goal_position();
        if (now > I.traj.end_time() - 0.01) {
          const Eigen::Vector3d end = I.traj.sample(I.traj.end_time()).p;
          if ((end - g).norm() <= I.goal->tolerance + 1e-6) {
            I.reached = true;
            I.goal.reset();
            I.state = ReplanState::WaitTarget;
          } else {
            I.state = ReplanState::GenNewTraj;
          }
        } else if ((sp.p - g).norm() < I.params.no_replan_distance) {
        } else if ((sp.p - I.traj_start).norm() < I.params.replan_distance) {
        } else {
          I.state = ReplanState::ReplanTraj;
        }
        break;
      }
      case ReplanState::EmergencyStop:
        if (odom.v.norm() < I.params.stop_speed && I.goal) I.state = ReplanState::GenNewTraj;
        break;
    }
    if (I.state == before || step.planned) break;
  }

  // Safety check: the whole remaining trajectory every safety_period (20 Hz); in between, every
  // update checks the next emergency_time seconds, so a collision too close to wait for the next
  // periodic check (a wall that just appeared) is handled in the update that first sees it.
  if ((I.state == ReplanState::ExecTraj || I.state == ReplanState::ReplanTraj) && I.has_traj && !step.replanned) {
    const int k = I.params.planner.front_end.map_inflation_cells;
    const std::optional<EscapeMap> escaped = I.escape ? std::optional<EscapeMap>(std::in_place, map, *I.escape)
                                                      : std::nullopt;
    const map::OccupancyQuery& checked = escaped ? static_cast<const map::OccupancyQuery&>(*escaped) : map;
    CollisionReport c;
    if (now - I.last_safety >= I.params.safety_period) {
      I.last_safety = now;
      c = I.traj.check_collision(checked, I.params.body, 0.01, now, k);
    } else {
      const double t_end = std::min(I.traj.end_time(), now + I.params.emergency_time);
      for (double t = now; c.collision_free; t = std::min(t + 0.01, t_end)) {
        const Setpoint sp = I.traj.sample(t);
        if (body_collides(checked, I.params.body, sp.p, sp.yaw, k)) {
          c.collision_free = false;
          c.first_collision_t = t;
          c.first_collision_p = sp.p;
        }
        if (t >= t_end) break;
      }
    }
    if (!c.collision_free) {
      ++I.stats.safety_triggers;
      if (!I.backing_off(now, &step) && I.plan_with_fallback(I.state_from_trajectory(now), map, now, &step)) {
        ++I.stats.replans;
        I.state = ReplanState::ExecTraj;
      } else if (c.first_collision_t - now < I.params.emergency_time) {
        I.emergency_stop(odom, now);
      } else {
        I.state = ReplanState::ReplanTraj;
      }
    }
  }
  step.state = I.state;
  return step;
}

Setpoint Replanner::setpoint(double t) const {
  if (impl_->has_traj) return impl_->traj.sample(t);
  Setpoint s;
  s.t = t;
  s.p = impl_->last_odom.p;
  s.mode = impl_->last_odom.mode;
  s.yaw = impl_->last_odom.yaw.value_or(0.0);
  return s;
}

ReplanState Replanner::state() const { return impl_->state; }
const Trajectory& Replanner::trajectory() const { return impl_->traj; }
bool Replanner::has_trajectory() const { return impl_->has_traj; }
bool Replanner::goal_reached() const { return impl_->reached; }
const ReplannerStats& Replanner::stats() const { return impl_->stats; }
const ReplannerParams& Replanner::params() const { return impl_->params; }
LocalPlanner& Replanner::planner() { return *impl_->planner; }

}  // namespace henav::plan
