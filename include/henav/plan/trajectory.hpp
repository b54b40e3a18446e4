#pragma once
// Trajectory: what AG-Planner hands to the robot (planner-spec.md §3 trajectory server, item 5).
// A uniform cubic B-spline, a locomotion mode per control point and a start time. sample(t)
// gives the setpoint {p, v, a, yaw, mode} the trajectory server publishes at 100 Hz.
//
// Modes. Control point modes come from the front end (or GroundJudge with its hysteresis, in
// control-point order). The setpoint at t is Ground only when every control point of the active
// span (the 4 that shape the curve at t) is Ground: with ground points held at ground height the
// setpoint is then exactly on the floor with vz = 0; any aerial point in the span makes it Aerial
// (so the robot takes off before the curve leaves the floor and lands after it is back).
//
// Yaw (precomputed at construction every kYawDt, linearly interpolated; sample() is pure):
//  * Ground: the velocity heading (non-holonomic, no sideways motion); below stopped_speed the
//    last heading is held (the initial yaw, if given, before the first motion).
//  * Aerial: EGO's trajectory-server rule: aim at the point look_ahead_s (1 s) ahead, held when
//    that point is closer than 0.1 m, rate-limited to max_aerial_yaw_rate (pi rad/s). EGO's
//    0.5/0.5 low-pass on yaw is not applied.
// At and after the end the final position is held with zero velocity and acceleration, in the
// last control point's mode (a trajectory that lands at its end is on the ground there).
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "henav/core/robot_body.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/bspline.hpp"
#include "henav/plan/energy.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/status.hpp"

namespace henav::plan {

struct Setpoint {
  double t = 0.0;  // absolute time (same clock as the trajectory's start time)
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  double yaw = 0.0;  // rad about z
  Mode mode = Mode::Ground;
};

// The state of a robot that tracks s exactly (the replanner's start on its own trajectory;
// perfect-tracking odometry in simulation).
inline State to_state(const Setpoint& s) {
  State o;
  o.p = s.p;
  o.v = s.v;
  o.a = s.a;
  o.mode = s.mode;
  o.yaw = s.yaw;
  return o;
}

struct TrajectoryYawOptions {
  double stopped_speed = 0.05;        // m/s: slower ground motion holds the heading
  double look_ahead_s = 1.0;          // s (EGO time_forward)
  double min_look_ahead_m = 0.1;      // m: shorter look-ahead holds the yaw (EGO)
  double max_aerial_yaw_rate = 3.14159265358979323846;  // rad/s (EGO)
};

// Result of Trajectory::check_collision.
struct CollisionReport {
  bool collision_free = true;
  double first_collision_t = -1.0;  // absolute time of the first colliding sample
  Eigen::Vector3d first_collision_p = Eigen::Vector3d::Zero();
};

class HENAV_API Trajectory {
 public:
  static constexpr double kYawDt = 0.01;  // s, yaw table step

  Trajectory() = default;  // empty (duration 0, no control points)
  // modes: one per control point (size must match) or empty = classified from z with `judge`
  // (hysteresis in control-point order). Throws henav::Error(InvalidArgument) for a spline
  // that is not cubic or a size mismatch. initial_yaw: heading before the first motion (empty:
  // the first motion's heading).
  Trajectory(UniformBspline spline, std::vector<Mode> modes, double start_time, const GroundJudge& judge = {},
             std::optional<double> initial_yaw = std::nullopt, const TrajectoryYawOptions& yaw = {});
  // EGO's emergency stop (§2.9): 6 identical control points at p, interval 1 s.
  static Trajectory stop_at(const Eigen::Vector3d& p, Mode mode, double start_time, double yaw = 0.0);

  bool empty() const { return spline_.num_control_points() < 4 || modes_.empty(); }
  const UniformBspline& spline() const { return spline_; }
  const std::vector<Mode>& modes() const { return modes_; }
  double start_time() const { return t0_; }
  double duration() const { return empty() ? 0.0 : spline_.duration(); }
  double end_time() const { return t0_ + duration(); }

  // Setpoint at absolute time t (clamped before the start; holds the end after it).
  Setpoint sample(double t) const;
  // Mode of the span active at absolute time t (see the header comment).
  Mode mode_at(double t) const;
  // Mode changes between consecutive spans (take-offs + landings).
  int mode_switches() const;
  // Energy through energy_breakdown() over mode samples every dt (<= 0: 0.01 s) on [start, end].
  EnergyBreakdown energy_breakdown(const EnergyModel& model, double dt = 0.01) const;
  double energy(const EnergyModel& model, double dt = 0.01) const { return energy_breakdown(model, dt).total_j(); }
  // Per-axis velocity/acceleration control points against the limits (B-spline convex hull).
  FeasibilityReport check_feasibility(const RobotLimits& limits, double tolerance,
                                      VelocityCheck velocity = VelocityCheck::ControlPolygon) const;

  // The robot body against the map every dt seconds (<= 0 or NaN: 0.01 s) from `from` (absolute
  // time; default the start) to the end of the WHOLE trajectory, plus the exact end; see
  // body_collides.
  CollisionReport check_collision(const map::OccupancyQuery& map, const RobotBody& body, double dt,
                                  double from = -1e300, int map_inflation_cells = 1,
                                  map::Predictions predictions = map::Predictions::Include) const;

 private:
  int span_of(double tl) const;
  void build_yaw_table(std::optional<double> initial_yaw, const TrajectoryYawOptions& yaw);

  UniformBspline spline_{};
  UniformBspline vel_{};
  UniformBspline acc_{};
  std::vector<Mode> modes_;
  std::vector<Mode> span_modes_;
  std::vector<double> yaw_table_;
  double t0_ = 0.0;
};

// True when an occupied map cell meets the axis-aligned bounding box of the robot body at p
// with heading yaw (the box itself at yaw 0, its footprint circle's square for a cylinder),
// shrunk by 1 mm so a body resting on the floor does not touch the cell below. As the front
// end's body check, the inflated queries are used only to cover the cells with fewer queries
// (2 * map_inflation_cells + 1 cells apart; the map's cube inflation must be at least that;
// 0 = query state() of every cell).
HENAV_API bool body_collides(const map::OccupancyQuery& map, const RobotBody& body, const Eigen::Vector3d& p,
                             double yaw, int map_inflation_cells = 1,
                             map::Predictions predictions = map::Predictions::Include);

}  // namespace henav::plan
