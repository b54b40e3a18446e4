#pragma once
// Replanner: EGO-Planner's replan FSM (planner-spec.md §3, item 6) around AgPlanner, driven by
// explicit calls (no threads, no timers): the caller calls update() at its control rate (EGO:
// 100 Hz) with the time, odometry and map, and setpoint(t) at the trajectory server's rate.
//
// States: Init -> WaitTarget (first update) -> GenNewTraj (goal set) -> ExecTraj.
//  * GenNewTraj: start = odometry p, v (a = 0); local target = the point of the straight line
//    start-of-goal -> goal (the global guide) at planning_horizon (7.5 m) from the start, or the
//    goal. Near the goal the local target is the goal itself or, when the body does not fit
//    there (checked as the front end checks its goal), the nearest point that fits (up to 1 m),
//    with the tolerance reduced by the shift. On success -> ExecTraj.
//  * ExecTraj, on the PLANNED position at t: finished (t > end - 0.01) -> WaitTarget when the
//    goal is reached, else GenNewTraj (a local target was reached); within no_replan_distance
//    (2.0 m) of the goal: no replan; within replan_distance (1.5 m) of this trajectory's start:
//    no replan; else -> ReplanTraj.
//  * ReplanTraj: start = the trajectory's p, v, a, mode at t. Three-stage fallback: (1) the
//    local target at the horizon, (2) a local target at half the horizon, (3) the local target
//    shifted sideways by a seeded random offset growing with consecutive failures (EGO's random
//    init analogue). Success -> ExecTraj (the new trajectory starts now); failure -> stays,
//    the old trajectory keeps running.
//  * Safety check every safety_period (0.05 s): the WHOLE remaining trajectory (EGO: 2/3) is
//    checked against the map, and in every other update the next emergency_time seconds (so an
//    imminent hit does not wait for the next period); on a hit the fallback replan runs at once; if it fails and the hit
//    is less than emergency_time (1 s) ahead -> EmergencyStop, else ReplanTraj.
//  * EmergencyStop: the stop trajectory at the odometry position (once); when |v_odom| <
//    stop_speed (0.1 m/s) -> GenNewTraj.
//  * Retry backoff (ours): after a plan whose three stages all failed (in any state), the next
//    plan waits retry_interval (0.1 s) x 2^(k - 1), at most max_retry_interval (1 s), where k
//    counts the failed plans since the last success; a success or a new goal resets it.
//    Meanwhile the robot follows its current trajectory (in ReplanTraj) or holds its last (stop)
//    one, and the safety check still runs every update: a hit closer than emergency_time while
//    waiting stops the robot, as a failed safety replan does. EGO retries every tick; a search
//    that proves the target unreachable can take a second, and retrying it at 100 Hz with an
//    unchanged map only repeats that work.
// A local target inside an obstacle is moved back along the guide line until the body fits.
// Escape (ours): when a plan is refused with StartInCollision (the inflated map covers the body
// at the robot's own position, e.g. a cell just seen beside it), the box the body covers there is
// treated as free for planning and for the safety check until the robot has left it; without
// this every planner refuses and the robot hovers in place until the trial's timeout.
// Geofence (ours): with params.geofence set, every map query the replanner and its planner make
// sees Occupied outside the fence, so no plan, target or detour leaves it.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/plan/local_planner.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/status.hpp"
#include "henav/plan/trajectory.hpp"

namespace henav::plan {

enum class ReplanState : std::uint8_t { Init = 0, WaitTarget, GenNewTraj, ReplanTraj, ExecTraj, EmergencyStop };

HENAV_API std::string_view to_string(ReplanState state) noexcept;

// An x-y rectangle (world frame, metres); z is bounded by the map's floor and ceiling.
struct Geofence {
  Eigen::Vector2d min = Eigen::Vector2d::Zero();
  Eigen::Vector2d max = Eigen::Vector2d::Zero();
  bool contains(const Eigen::Vector3d& p) const {
    return p.x() >= min.x() && p.x() <= max.x() && p.y() >= min.y() && p.y() <= max.y();
  }
};

// Defaults: EGO / HE-Nav launch values (planner-spec.md §3) unless marked "ours".
struct HENAV_API ReplannerParams {
  AgPlannerParams planner{};
  RobotLimits limits{};
  RobotBody body{};
  double replan_distance = 1.5;     // m travelled from the trajectory start before a replan (thresh_replan)
  double no_replan_distance = 2.0;  // m from the goal inside which no replan (thresh_no_replan)
  double planning_horizon = 7.5;    // m, local target distance
  double emergency_time = 1.0;      // s: a collision closer than this with no new plan stops the robot
  double safety_period = 0.05;      // s between safety checks (20 Hz)
  double stop_speed = 0.1;          // m/s: leave EmergencyStop below this odometry speed
  double plan_time_limit_ms = 0.0;  // per plan() call; 0 = no limit (deterministic; ours)
  double min_target_distance = 0.2; // m: closer local targets are not planned to (EGO)
  double retry_interval = 0.1;      // s before retrying after a failed plan, doubled per failure (ours; 0 = every update)
  double max_retry_interval = 1.0;  // s, the cap of that backoff (ours)
  double goal_tolerance = 0.3;      // m, used when set_goal gets no tolerance (<= 0)
  std::uint64_t seed = 1;           // for the third fallback stage
  // Horizontal box every plan, local target and safety check stays inside: outside it every
  // cell is Occupied (ours; the original planners had the same limit from their fixed map
  // size). Unset: no fence. Trials set it to the world's bounds with TrialSpec::geofence.
  std::optional<Geofence> geofence;
  // Called before every plan() call with the problem exactly as the planner gets it (its map
  // fenced and with the escape box cleared) and the update's time; for tools that record plan
  // inputs (PlanSnapshot, `henav sim --snapshot-at`). Empty: nothing. Must not keep the map.
  std::function<void(const PlanningProblem& problem, double now)> on_plan;
  Status validate() const;
};

// One plan() call of an update, for tracing (`henav sim --trace`): what was asked and what came
// back. The route fields describe the returned trajectory from the planning time on (all zero
// when none came back).
struct PlanAttempt {
  int stage = 0;  // of the three-stage fallback: 0 target at the horizon, 1 at half of it, 2 shifted sideways
  State start;    // the plan's start state
  Goal target;    // the local target planned to
  PlanStatus status = PlanStatus::InvalidInput;
  std::string message;
  bool adopted = false;  // became the replanner's trajectory
  double duration = 0.0;  // s, from the planning time to the trajectory's end
  Eigen::Vector3d end = Eigen::Vector3d::Zero();
  Aabb extent;            // of the positions sampled every 0.05 s
  double fly_time = 0.0;  // s of that duration in Mode::Aerial
  PlanTimings timings;    // wall clock of the call (PlanResult::timings)
  std::size_t expansions = 0;  // front-end expansions (PlanResult::search; 0 without a kinodynamic search)
};

// The PlanAttempt record of a plan() call made at `now` from `start` to `target` (the route
// fields sampled every 0.05 s of its trajectory; all zero without one).
HENAV_API PlanAttempt describe_plan(int stage, const State& start, const Goal& target, const PlanResult& r,
                                    double now);

struct ReplanStep {
  ReplanState state = ReplanState::Init;  // after this update
  bool replanned = false;                 // a new trajectory was adopted in this update
  bool planned = false;                   // plan() ran in this update
  PlanStatus last_status = PlanStatus::InvalidInput;  // of the last plan() call in this update (or before)
  PlanTimings timings;                    // of that call
  std::string message;
  // The plan() calls of this update, in order, one per fallback stage; a stage answered
  // StartInCollision and planned again with the escape box (ReplannerStats::escapes) lists the
  // second call only.
  std::vector<PlanAttempt> attempts;
};

struct ReplannerStats {
  int plan_calls = 0;
  int new_trajectories = 0;  // GenNewTraj successes
  int replans = 0;           // ReplanTraj / safety successes
  int failures = 0;
  int emergency_stops = 0;
  int safety_triggers = 0;
  int escapes = 0;           // plans from a start the inflated map covered (planned with that box cleared)
  int deferred = 0;          // plans skipped by the retry backoff (GenNewTraj, ReplanTraj or safety)
};

class HENAV_API Replanner {
 public:
  // Throws henav::Error(InvalidArgument) when params.validate() fails.
  explicit Replanner(const ReplannerParams& params = {});
  // Runs `planner` instead of an AgPlanner built from params.planner (null: that AgPlanner). The
  // FSM still uses params.planner's front_end floor height, body margin and ground judge.
  Replanner(const ReplannerParams& params, std::unique_ptr<LocalPlanner> planner);
  ~Replanner();
  Replanner(Replanner&&) noexcept;
  Replanner& operator=(Replanner&&) noexcept;
  Replanner(const Replanner&) = delete;
  Replanner& operator=(const Replanner&) = delete;

  // A new goal (replaces the current one). Returns InvalidArgument-like failure for NaN.
  Status set_goal(const Goal& goal);
  // One FSM step. `map` is queried only during the call.
  ReplanStep update(double now, const State& odometry, const map::OccupancyQuery& map);
  // The trajectory server: the setpoint of the current trajectory at t (before any trajectory:
  // the last odometry, at rest).
  Setpoint setpoint(double t) const;

  ReplanState state() const;
  const Trajectory& trajectory() const;
  bool has_trajectory() const;
  bool goal_reached() const;
  const ReplannerStats& stats() const;
  const ReplannerParams& params() const;
  LocalPlanner& planner();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace henav::plan
