#pragma once
// AgPlanner: AG-Planner as HE-Nav's paper describes it (he-nav-paper.tex §IV; planner-spec.md
// §2.1, §2.6-2.9, items 2(b) and 5): the energy-aware kinodynamic hybrid A* front end seeds
// EGO's rebound optimiser, with a ground/aerial mode per control point.
//
// plan():
//  1. problem.validate() (InvalidInput), then HybridAStar::search. A front-end failure is the
//     result (StartInCollision, GoalInCollision, GoalUnreachable, PoolExhausted, Timeout, ...).
//  2. The path is sampled uniformly at ts' <= ts = control_point_distance / max_vel * 1.2 (0.24 s
//     with the defaults; ts' = T / ceil(T / ts), at least 7 samples) and fitted to a uniform cubic
//     (parameterize_to_bspline) with the start/end velocity and acceleration of the path.
//  3. Control point i takes the mode of path sample i - 1 (clamped; knot point k is shaped by
//     Q_k..Q_k+2 around Q_k+1); ground control points are held at the ground height and no
//     control point of any candidate goes below it (so no point of the spline does: the map's
//     floor is not inflated, and the true floor is exact).
//  4. BsplineOptimizer::optimize (rebound, restarts, time re-allocation, refinement), by default
//     on the configuration space of the body (detail::BodySpaceMap: a control point "collides"
//     where the body grown by the front end's margin does not fit), so its collision cost, guide
//     A* and checks keep the whole body out of obstacles, not only the centre.
//  5. The result must pass the whole-trajectory body check (detail::BodyClearance: the body
//     grown by half the front end's margin, any yaw, samples at most that margin apart along the
//     curve, so the true body is clear between samples) and the feasibility check (limits *
//     (1 + feasibility_tolerance)).
//  6. Otherwise, when the front-end path itself is collision-free, the fit of step 2 (re-fitted at
//     ts'/2 .. ts'/6 and time re-allocated when needed; from rest, slowed down uniformly when the
//     re-allocation cannot bring it within the limits) is returned instead: the status is the front end's
//     (Success or ApproximateSuccess), `used_fallback` is true and the message says so. A
//     collision-free plan is never thrown away. Without a usable trajectory: OptimizerFailed (or
//     Timeout / Cancelled when the Termination ended the optimiser).
// Never throws for planning outcomes. Not thread-safe; separate instances are independent.
#include <cstddef>
#include <memory>
#include <string>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/plan/local_planner.hpp"
#include "henav/plan/optimizer.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/status.hpp"
#include "henav/plan/termination.hpp"
#include "henav/plan/trajectory.hpp"

namespace henav::plan {

// AgPlannerParams::optimizer.max_guide_expansions (ours, measured: docs/plan.md, Numbers).
inline constexpr std::size_t kAgGuideExpansions = 100000;

struct HENAV_API AgPlannerParams {
  HybridAStarParams front_end{};
  // EGO's defaults plus a guide A* work budget (ours, kAgGuideExpansions): the optimisations
  // that end well use a few thousand expansions; the ones that ran for seconds (searches that
  // find nothing, restart after restart) ended in step 6 anyway.
  OptimizerParams optimizer = [] {
    OptimizerParams o;
    o.max_guide_expansions = kAgGuideExpansions;
    return o;
  }();
  // Threshold and hysteresis for labels not given by the front end; ground_height is replaced at
  // plan() by front_end.floor_height + body.half_height().
  GroundJudge ground_judge{};
  bool optimize = true;            // false: return the fitted front-end path (front-end-only baseline)
  bool fallback_to_front_end = true;  // step 6 above
  int min_samples = 7;             // EGO: at least 7 initial points
  // Final body checks sample the curve at most 2 x (body_margin / 2) apart along it (so the true
  // body is clear between samples); > 0: also at most collision_check_dt * max_vel apart.
  double collision_check_dt = 0.0;
  // The back end (collision cost, guide A*, its checks) works in the configuration space of the
  // body grown by optimizer_body_margin (detail::BodySpaceMap), not on the centre point (ours;
  // EGO's cost is point-based, which left many optimised trajectories touching obstacles).
  bool body_aware_optimizer = true;
  double optimizer_body_margin = -1.0;  // m (ours); < 0: front_end.body_margin (the front end's C-space)
  TrajectoryYawOptions yaw{};

  // Checks every part; the message names the field.
  Status validate() const;
};

class HENAV_API AgPlanner final : public LocalPlanner {
 public:
  // Throws henav::Error(InvalidArgument) when params.validate() fails.
  explicit AgPlanner(const AgPlannerParams& params = {});
  ~AgPlanner();
  AgPlanner(AgPlanner&&) noexcept;
  AgPlanner& operator=(AgPlanner&&) noexcept;
  AgPlanner(const AgPlanner&) = delete;
  AgPlanner& operator=(const AgPlanner&) = delete;

  const AgPlannerParams& params() const;

  // start_time: absolute time stamped on the trajectory (its t = 0).
  PlanResult plan(const PlanningProblem& problem, const Termination& termination = Termination::never(),
                  double start_time = 0.0) override;
  std::string_view name() const override { return "ag"; }

 private:
  struct Impl;
  // One pass of the pipeline with this front end (plan() retries with the any-yaw one).
  PlanResult plan_with(HybridAStar& front, const PlanningProblem& problem, const Termination& termination,
                       double start_time);
  std::unique_ptr<Impl> impl_;
};

}  // namespace henav::plan
