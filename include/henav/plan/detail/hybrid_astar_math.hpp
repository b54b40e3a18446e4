#pragma once
// Internals of HybridAStar exposed for unit tests: the OBVP heuristic, the quartic solver, the
// time index and the edge-cost rule. Not part of the stable API.
#include <cmath>

#include <Eigen/Core>

#include "henav/export.hpp"
#include "henav/plan/hybrid_astar.hpp"

namespace henav::plan::detail {

// Real roots of x^4 + p x^2 + q x + r = 0 (Ferrari, resolvent root by bisection). Returns the
// count written to roots[0..3] (duplicates possible).
HENAV_API int solve_depressed_quartic(double p, double q, double r, double roots[4]);

struct ObvpCost {
  double cost = 0.0;      // J(T*)
  double duration = 0.0;  // T*
};

// Fast-Planner's minimum time-and-effort double-integrator cost from (p0, v0) to (p1, v1):
// J(T) = 12|dp|^2/T^3 - 12 (v0 + v1).dp/T^2 + 4(|v0|^2 + v0.v1 + |v1|^2)/T + rho T, minimised
// over the positive roots of dJ/dT and T_bar = |dp|_inf / (0.5 max_vel), keeping T >= T_bar
// (planner-spec §4.1).
HENAV_API ObvpCost obvp_cost(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0, const Eigen::Vector3d& p1,
                             const Eigen::Vector3d& v1, double rho, double max_vel);

// Per-axis cubic p(t) = p0 + v0 t + c2 t^2 + c3 t^3 with p(T) = p1, v(T) = v1.
inline void cubic_coefficients(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0, const Eigen::Vector3d& p1,
                               const Eigen::Vector3d& v1, double T, Eigen::Vector3d& c2, Eigen::Vector3d& c3) {
  const Eigen::Vector3d dp = p1 - p0 - v0 * T;
  const Eigen::Vector3d dv = v1 - v0;
  c2 = 3.0 * dp / (T * T) - dv / T;
  c3 = (-2.0 * dp + dv * T) / (T * T * T);
}

// Time index for the optional time dimension of the node hash. (AGRNav's copy of this function
// has no return statement, which is undefined behaviour; planner-spec §4.1.)
inline int time_to_index(double t, double time_origin, double time_resolution) {
  return static_cast<int>(std::floor((t - time_origin) / time_resolution));
}

struct EdgeCost {
  double g = 0.0;        // cost-to-come of the child
  double penalty = 0.0;  // the TABV state penalty included in g (0 unless tabv_compat)
};

// Cost-to-come of a child reached by a primitive of `duration` s with control effort
// `effort` = integral of |a|^2 dt, from a parent with cost g_parent (holding penalty_parent).
// Default: g_parent + effort + w_time T + w_energy (power(mode) / drive) T
//          + w_energy switch_energy(parent_mode, child_mode) / drive   -- accumulates;
//          mode is Aerial when either end is (take-off and landing primitives are flown).
// tabv_compat: g_parent - penalty_parent + effort + w_time T + pen(child), with
//          pen = flying_cost * h / barrier_max + flying_cost_base for h >= ground_judge, else 0,
//          h = child height above the ground height -- TABV's non-accumulating rule.
HENAV_API EdgeCost edge_cost(const HybridAStarParams& params, double g_parent, double penalty_parent,
                             Mode parent_mode, Mode child_mode, double child_height, double effort,
                             double duration);

}  // namespace henav::plan::detail
