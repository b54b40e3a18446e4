#pragma once
// BsplineOptimizer: EGO-Planner's ESDF-free rebound optimisation of a uniform cubic B-spline
// (planner-spec.md §2.2-2.8) with the HE-Nav paper's additions (he-nav-paper.tex §IV):
//   rebound:    lambda_s J_s + lambda_c J_c + lambda_f (J_v + J_a [+ J_j]) + lambda_n J_n
//   refinement: lambda_s J_s + lambda_fit J_fit + lambda_f (J_v + J_a [+ J_j]) + lambda_n J_n
// solved with NLopt LD_LBFGS (inside src/plan only; its exceptions become statuses).
//
// Steps of optimize(): label control points ground/aerial (problem.modes or GroundJudge with
// hysteresis) and hold ground z at ground height (removed from the decision variables); find the
// colliding stretches of the control polygon and their {p, v} pairs from guide A* paths; L-BFGS
// with EGO's rebound trigger (evaluation > 3 and mean J_s < 0.1: new obstacles get new pairs and
// the solver restarts, up to 20 times); a dense collision check of the WHOLE trajectory (EGO:
// first 2/3) with up to 3 restarts doubling lambda_c; then, when velocity/acceleration exceed
// the limits by more than the tolerance, EGO's time re-allocation and fitness refinement.
//
// The first and last `order` (3) control points are fixed: they pin the start and end state.
// Not thread-safe; separate instances are independent. Cost evaluation (the solver's inner
// loop) allocates nothing: buffers are sized once per optimize() call and reused; the guide A*
// inside a rebound reuses its own pool.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/bspline.hpp"
#include "henav/plan/guide_astar.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/status.hpp"
#include "henav/plan/termination.hpp"

namespace henav::plan {

// Defaults: HE-Nav launch values = EGO's (planner-spec.md §2.0), unless marked "ours".
struct HENAV_API OptimizerParams {
  double lambda_smooth = 1.0;       // lambda_s (EGO / HE-Nav optimization/lambda_smooth)
  double lambda_collision = 0.5;    // lambda_c (HE-Nav sim launch; its px4 launch uses 10.5)
  double lambda_feasibility = 0.1;  // lambda_f (EGO / HE-Nav)
  double lambda_fitness = 1.0;      // lambda_fit, refinement only (EGO / HE-Nav)
  double lambda_curvature = 0.1;    // lambda_n on ground points (ours; see costs/curvature.hpp)
  double kappa_max = 0.5;           // rad/m (TABV)
  double dist0 = 0.5;               // m, clearance sf of the {p, v} cost (EGO optimization/dist0)
  // m, spacing of the initial control points (EGO manager/control_points_distance). Not used by
  // optimize() itself; knot_interval_for() turns it into ts for callers building the initial spline.
  double control_point_distance = 0.4;
  double feasibility_tolerance = 0.05;  // EGO manager/feasibility_tolerance
  // How the limits are checked after the rebound stage (and by AgPlanner's final checks). EGO
  // checks the control polygon, which a fast start (v0, a0) near the limits fails by itself: its
  // first velocity point v0 - a0 * dt / 2 is fixed and re-allocation only raises it, so fast
  // in-flight replans fail. CurveAtStart judges those points on the curve (ours); measured in
  // closed loop it is not better yet (docs/plan-backend.md), so EGO's check stays the default.
  VelocityCheck velocity_check = VelocityCheck::ControlPolygon;
  bool enable_jerk = false;             // the paper's J_j; off = EGO parity (neither code has it)
  int lbfgs_memory = 16;                // EGO LBFGS mem_size; NLopt set_vector_storage
  // L-BFGS budget per solver run. EGO counts iterations (LBFGS-Lite); NLopt counts evaluations,
  // so this is the maxeval given to NLopt (an accepted step usually costs one evaluation).
  int max_iterations = 200;
  double epsilon_rebound = 0.01;   // EGO g_epsilon: stop when |g| / max(1, |x|) < epsilon
  double epsilon_refine = 0.001;   // EGO refine g_epsilon
  int max_rebounds = 20;           // EGO rebound_times limit
  int max_restarts = 3;            // EGO restart_nums limit (lambda_c doubled each time)
  int rebound_min_evaluations = 3;  // EGO: rebound check only when iter > 3
  double rebound_smoothness = 0.1;  // EGO: ... and J_s / (N - 2 order) < 0.1
  // true (ours): collision checks cover the whole trajectory; false = EGO's first 2/3, which lets
  // contacts in the last third through.
  bool check_whole_trajectory = true;
  bool refine = true;              // time re-allocation + refinement when limits are exceeded
  // Refinement rounds (ours). EGO runs one; its lambda_fit-doubling retry is dead code. We retry
  // with lambda_fit doubled while the refined spline collides, and re-allocate again while it
  // still exceeds the limits.
  int max_refine_rounds = 3;
  GuideAStarParams astar{};        // guide A* for the {p, v} pairs
  // Total guide A* expansions per optimize() (ours; 0 = no limit, as EGO, whose only bound is
  // astar.max_time per search). Spent: no more pairs are made and no restart is tried, so an
  // optimisation that keeps finding nothing ends as Infeasible in bounded, repeatable work.
  std::size_t max_guide_expansions = 0;

  Status validate() const;
  // ts = control_point_distance / max_vel * 1.2 (EGO reboundReplan).
  double knot_interval_for(double max_vel) const { return control_point_distance / max_vel * 1.2; }
};

struct HENAV_API OptimizeProblem {
  const map::OccupancyQuery* map = nullptr;  // not owned; inflated occupancy is used
  double knot_interval = 0.24;               // ts of the initial control points, s
  RobotLimits limits{};                      // per-axis max_vel / max_acc / max_jerk
  // Per control point (from the front end). Empty: classified from z with `ground_judge`
  // (with its hysteresis). Size must otherwise equal the number of control points.
  std::vector<Mode> modes;
  GroundJudge ground_judge{};  // ground height (body centre on the floor) and aerial threshold
  Status validate(Eigen::Index num_control_points) const;
};

enum class OptimizeStatus : std::uint8_t {
  Converged = 0,     // collision-free and within limits; the last solver run met its epsilon
  MaxIterations,     // collision-free and within limits; the last run used its whole budget
  Timeout,           // the Termination deadline passed (best control points so far returned)
  Infeasible,        // still colliding after the restarts, start in an obstacle, or limits unmet
  NumericalFailure,  // non-finite cost/gradient or an NLopt failure
  InvalidInput,      // NaN control points, too few points, null map, bad params
  Cancelled,         // the Termination cancel flag was raised
};

HENAV_API std::string_view to_string(OptimizeStatus status) noexcept;
// Converged / MaxIterations -> Success, Timeout -> Timeout, Cancelled -> Cancelled,
// InvalidInput -> InvalidInput, the rest -> OptimizerFailed.
HENAV_API PlanStatus to_plan_status(OptimizeStatus status) noexcept;

struct OptimizeSummary {
  OptimizeStatus status = OptimizeStatus::InvalidInput;
  Eigen::MatrixXd control_points;  // 3 x N result (the input on InvalidInput / immediate timeout)
  double knot_interval = 0.0;      // after time re-allocation
  std::vector<Mode> modes;         // per control point, as used
  // Final weighted cost per term of the last stage (rebound, or refinement when it ran),
  // keyed by CostTerm::name().
  std::map<std::string, double> term_costs;
  double final_cost = 0.0;
  int iterations = 0;      // objective evaluations, all solver runs
  int solver_runs = 0;
  int rebounds = 0;
  int restarts = 0;
  int refine_rounds = 0;   // time re-allocations performed
  double time_ratio = 1.0; // total duration stretch
  bool collision_free = false;
  bool feasible = false;   // v / a within limit * (1 + tolerance)
  std::size_t pairs = 0;   // {p, v} pairs at the end of the rebound stage
  std::size_t guide_expansions = 0;  // guide A* expansions, all searches
  bool guide_budget_spent = false;   // OptimizerParams::max_guide_expansions reached
  double rebound_ms = 0.0;
  double refine_ms = 0.0;
  std::string message;

  UniformBspline trajectory() const { return UniformBspline(control_points, knot_interval); }
};

class HENAV_API BsplineOptimizer {
 public:
  // Throws henav::Error(InvalidArgument) when params.validate() fails.
  explicit BsplineOptimizer(const OptimizerParams& params = {});
  ~BsplineOptimizer();
  BsplineOptimizer(BsplineOptimizer&&) noexcept;
  BsplineOptimizer& operator=(BsplineOptimizer&&) noexcept;
  BsplineOptimizer(const BsplineOptimizer&) = delete;
  BsplineOptimizer& operator=(const BsplineOptimizer&) = delete;

  const OptimizerParams& params() const noexcept { return params_; }

  // Never throws for bad input or solver trouble: every outcome is a status (bad_alloc aside).
  OptimizeSummary optimize(const Eigen::MatrixXd& initial_control_points, const OptimizeProblem& problem,
                           const Termination& termination);

 private:
  struct Impl;
  OptimizerParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace henav::plan
