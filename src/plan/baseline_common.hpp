#pragma once
// Private helpers shared by the baseline planners (src/plan/baseline_*.cpp): body checks, a
// configuration-space map view, floor handling, the final usability check and the
// time-parameterisation of a polyline into a uniform cubic B-spline.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "henav/core/robot_body.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/bspline.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/trajectory.hpp"
#include "path_fit.hpp"

namespace henav::plan::baseline_detail {

using Clock = std::chrono::steady_clock;
inline double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The body grown by `margin` on every side (the final check's body, as AgPlanner's).
RobotBody grown_body(const RobotBody& b, double margin);
// A box holding the body grown by margin at ANY yaw: the square of the grown footprint circle
// (radius |(hx + margin, hy + margin)| for a box body), half height + margin vertically.
RobotBody footprint_box(const RobotBody& b, double margin);

// Configuration-space view of a map: a point is "occupied inflated" when the footprint box at
// it meets an occupied cell (body_collides), except within `relax_radius` of `relax_centre`,
// where the grown body itself at yaw `relax_yaw` is used (a start near a wall is not blocked).
// state() and bounds() pass through. Not thread-safe (query counter).
class CspaceMap final : public map::OccupancyQuery {
 public:
  CspaceMap(const map::OccupancyQuery& base, const RobotBody& body, double margin, int map_inflation_cells);
  void set_relax(const Eigen::Vector3d& centre, double radius, double yaw);

  double resolution() const override { return base_->resolution(); }
  Aabb bounds() const override { return base_->bounds(); }
  map::CellState state(const Eigen::Vector3d& p, map::Predictions pr = map::Predictions::Include) const override {
    return base_->state(p, pr);
  }
  bool is_occupied_inflated(const Eigen::Vector3d& p, map::Predictions pr = map::Predictions::Include) const override;
  bool ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                   map::Predictions pr = map::Predictions::Include, Eigen::Vector3d* hit = nullptr) const override;

 private:
  const map::OccupancyQuery* base_;
  RobotBody box_, near_;
  int k_;
  Eigen::Vector3d relax_c_ = Eigen::Vector3d::Zero();
  double relax_r_ = -1.0, relax_yaw_ = 0.0;
};

using detail::hold_floor;  // path_fit.hpp
// GroundJudge with its hysteresis in control-point order, starting from `first`'s label.
std::vector<Mode> classify_modes(const Eigen::MatrixXd& q, const GroundJudge& judge);

// The final check every baseline applies: feasibility within limits * (1 + tolerance), then the
// body (grown) against `m` every dt over the first `fraction` of the duration (1: whole, plus the
// end). Returns true when usable, else false and a reason.
// `over_limits` (optional) tells which of the two failed.
bool trajectory_usable(const Trajectory& tr, const map::OccupancyQuery& m, const RobotBody& body, const RobotLimits& limits,
                       double tolerance, double dt, int map_inflation_cells, double fraction, std::string* why,
                       bool* over_limits = nullptr);

struct PolylineFit {
  Eigen::MatrixXd q;  // 3 x N control points
  double ts = 0.0;
  BoundaryDerivatives bd;
  double duration = 0.0;  // of the speed profile
};

// Time-parameterises `poly` (>= 2 points, length > 0) with a trapezoidal speed profile (from the
// start speed along the first segment, at most v_cruise, accelerations +-accel, to rest at the
// end), samples it at ts = T / n <= ts_max (n >= min_samples - 1) and fits a uniform cubic with
// start velocity/acceleration v0 / a0 and zero end derivatives.
//
// PolylineProfileOptions (defaults: the rule above, as ego's fits use it):
//  * corner_dv > 0: a vertex's speed is instead the largest one whose direction change there,
//    2 v sin(turn / 2), is at most corner_dv (m/s): sharp corners are passed nearly at rest, so
//    a cubic through the samples neither cuts them nor needs more than the limits to follow.
//  * absorb_start_velocity: the part of v0 not along the first segment (sideways, or backwards)
//    is taken out smoothly: the samples get the offset r t (1 - t / T)^2 (r that part, T =
//    4 |r| / accel, so its acceleration stays within accel), which matches v0 at the start and
//    vanishes from T on; the samples then agree with the pinned start velocity.
struct PolylineProfileOptions {
  double corner_dv = 0.0;
  bool absorb_start_velocity = false;
};
PolylineFit fit_polyline(const std::vector<Eigen::Vector3d>& poly, const Eigen::Vector3d& v0, const Eigen::Vector3d& a0,
                         double v_cruise, double accel, double ts_max, int min_samples,
                         const PolylineProfileOptions& options = {});

// EGO's time re-allocation until within the limits (at most `rounds`), holding the floor with
// `modes` (same size as the control points) after each.
UniformBspline reallocate_until_feasible(UniformBspline sp, const BoundaryDerivatives& bd, const RobotLimits& limits,
                                         double tolerance, int rounds, const std::vector<Mode>& modes, double ground_z);

// Greedy line-of-sight shortcut of a lattice path: from each anchor, the farthest later point
// whose straight segment is free (samples every `step`) under `blocked`, never across a change
// of `keep` (e.g. the mode), so runs stay apart.
template <class Blocked, class Key>
std::vector<Eigen::Vector3d> shortcut_path(const std::vector<Eigen::Vector3d>& path, double step, Blocked&& blocked,
                                           Key&& keep) {
  if (path.size() <= 2) return path;
  auto free_line = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    for (int k = 1; k < n; ++k)
      if (blocked(a + (b - a) * (static_cast<double>(k) / n))) return false;
    return true;
  };
  std::vector<Eigen::Vector3d> out;
  out.push_back(path.front());
  std::size_t i = 0;
  while (i + 1 < path.size()) {
    std::size_t best = i + 1;
    for (std::size_t j = i + 2; j < path.size(); ++j) {
      if (keep(path[j - 1]) != keep(path[i]) || keep(path[j]) != keep(path[i])) break;
      if (!free_line(path[i], path[j])) break;
      best = j;
    }
    out.push_back(path[best]);
    i = best;
  }
  return out;
}

}  // namespace henav::plan::baseline_detail
