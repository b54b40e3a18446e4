#pragma once
// The baselines of the HE-Nav experiments (he-nav-paper.tex Table I, §V; issue 5 §3), as
// LocalPlanner implementations so they run in the same replanner / trial harness as AgPlanner:
//
//  * "ego"   EGO-Planner (Zhou et al. 2020) as a multicopter planner on the AGR: a straight
//            initial path that ignores obstacles (take-off leg, cruise at EGO's flight height,
//            descent leg), uniform cubic B-spline, EGO's {p, v} rebound optimisation with
//            guide A* (BsplineOptimizer, no aerial penalty), time re-allocation and refinement.
//            Every control point is Aerial: no ground preference, it flies everywhere.
//  * "esdf"  an ESDF-based AGR planner like TABV / AGRNav (Zhang et al. 2022, Wang et al. 2024):
//            the kinodynamic hybrid A* with TABV's NON-accumulating aerial penalty
//            (HybridAStarParams::tabv_compat), a B-spline through its samples optimised with
//            NLopt LD_LBFGS on smoothness + ESDF distance + feasibility (+ endpoint, + ground
//            curvature), over a map::Esdf rebuilt from the local map after each
//            notify_map_updated() (timings.map_prep_ms).
//  * "astar" an HDF-style planner (Fan et al. 2019; TABV's "benchmark" mode): geometric grid A*
//            with an aerial (height) penalty, no optimisation; the (shortcut) path becomes a
//            time-parameterised B-spline within the velocity / acceleration limits, modes from
//            the GroundJudge.
//
// docs/baselines.md says what each reproduces from the original code and what it does not.
// All three: plan() never throws for planning outcomes (InvalidInput for a bad problem; the
// PlanStatus of what happened otherwise); a returned trajectory has passed the robot-body
// collision check against the map (whole trajectory unless EGO's 2/3 check is asked for) and
// the feasibility check (limits * (1 + tolerance)). The factories throw henav::Error
// (InvalidArgument) when params.validate() fails. Not thread-safe; one instance per thread.
#include <cstddef>
#include <memory>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/map/esdf.hpp"
#include "henav/plan/cost_term.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/plan/local_planner.hpp"
#include "henav/plan/optimizer.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/trajectory.hpp"

namespace henav::plan {

// Collision handling shared by the baselines (ours: the originals inflate the map by 0.1 m and
// have no body model).
struct HENAV_API BaselineBodyParams {
  double body_margin = 0.02;     // m added to the body for the final check (as HybridAStarParams::body_margin)
  int map_inflation_cells = 1;   // the map's cube inflation in cells (HE-Nav 0.08 m -> 1 cell)
  double collision_check_dt = 0.0;  // s between final body checks; 0 = a quarter cell at max_vel (as AgPlanner)
  Status validate(const char* owner) const;
};

// ---- ego ----------------------------------------------------------------------------------
// Defaults: EGO-Planner @ bfda512 / HE-Nav launch (planner-spec.md §2.0), unless "ours".
struct HENAV_API EgoPlannerParams {
  EgoPlannerParams();
  // EGO's rebound optimiser and refinement (lambda_s 1, lambda_c 0.5, lambda_f 0.1, lambda_fit 1,
  // dist0 0.5, control points 0.4 m apart, L-BFGS memory 16 / 200, eps 0.01 / 0.001, 20
  // rebounds, 3 restarts). optimizer.astar.aerial_penalty is 0 here (plain EGO's dyn_a_star has
  // none; HE-Nav's +2 never worked, planner-spec §1).
  OptimizerParams optimizer{};
  double flight_height = 1.0;  // m, body-centre z of the cruise (EGO's FSM hard-codes goal z = 1.0)
  // Rise per horizontal metre of the initial path's take-off and descent legs (ours; EGO's
  // straight line from a ground start to a z = 1 target rises over the whole distance).
  double climb_slope = 1.0;
  // The initial path ends at the goal's own height (a ground goal: on the floor, still flown
  // as Aerial) so a trial's goal tolerance can be met (ours); false: the goal is raised to
  // flight_height as EGO does, and the trajectory ends there.
  bool descend_to_goal = true;
  // EGO checks only the nearer ~2/3 of the trajectory (optimiser and final check). false (ours,
  // default): the whole trajectory, as AgPlanner. The trial harness checks the true world anyway.
  bool check_first_two_thirds = false;
  // When the straight initial path fails, retry with the initial path from a geometric grid A*
  // (GuideAStar, no aerial penalty) shortcut by line of sight (ours; EGO retries with a random
  // mid-point min-snap, the replanner's third fallback stage plays that role here).
  bool astar_initial_path_fallback = true;
  // The optimiser and its guide A* see obstacles grown by the robot's footprint radius + margin
  // (configuration space), as EGO users set obstacles_inflation to the robot radius (ours).
  bool configuration_space = true;
  double start_relax_radius = 0.3;  // m: within this of the start the body itself is used, not its footprint square (ours)
  int min_samples = 7;              // EGO: at least 7 initial points
  double floor_height = 0.0;        // m; no control point below floor + body half height
  BaselineBodyParams body{};
  TrajectoryYawOptions yaw{};
  Status validate() const;
};

// ---- esdf ---------------------------------------------------------------------------------
// Defaults: TABV @ b95ee31 / AGRNav @ 4ef8903 (planner-spec.md §4.2, §4.3) and Fast-Planner
// (FP, §4.1), unless "ours".
struct HENAV_API EsdfPlannerParams {
  EsdfPlannerParams();
  // Front end: HybridAStar with tabv_compat = true (flying nodes pay 10 + 10 z, replacing the
  // parent's penalty), lambda_heu 3.0 and horizon 5.0 (TABV), the rest Fast-Planner's.
  HybridAStarParams front_end{};
  map::EsdfOptions esdf{};       // inflated occupancy, as FP's sdf_map updateESDF3d
  // The ESDF covers the map's bounds from esdf_floor to one cell above esdf_ceiling: the floor
  // is not an obstacle of the field (ground points would be pushed off it), the virtual
  // ceiling is (TABV's ceiling layer).
  double esdf_floor = 0.0;       // m
  double esdf_ceiling = 2.5;     // m (HE-Nav virtual ceiling)
  // Extra xy margin around the start/goal box the ESDF covers; <= 0: the map's whole bounds
  // (FP updates the ESDF over its local update box, ±5.5 m around the robot in HE-Nav).
  double esdf_region_margin = 0.0;
  double control_point_distance = 0.5;  // m, ts = ctrl_pt_dist / max_vel (TABV / FP)
  int min_segments = 8;                  // FP getSamples: seg_num >= 8
  double lambda_smooth = 10.0;       // lambda1 (TABV / FP)
  double lambda_distance = 5.0;      // lambda2 (TABV / FP)
  double dist0 = 0.4;                // m, ESDF clearance (TABV / FP)
  double lambda_feasibility = 1e-5;  // lambda3 (TABV / FP): (v^2 - vmax^2)^2, (a^2 - amax^2)^2 per axis
  double lambda_endpoint = 0.01;     // lambda4 (TABV / FP), only when the search did not reach the goal
  double lambda_curvature = 5e-3;    // lambda6 on ground points (AGRNav; TABV 1e-4), true gradient (CurvatureCost)
  double kappa_max = 0.5;            // rad/m (TABV)
  int max_evaluations = 300;         // NLopt maxeval (TABV)
  double max_time_ms = 0.0;          // NLopt maxtime; TABV uses 5 ms; 0 (ours) = none, so results are reproducible
  double xtol_rel = 1e-5;            // (TABV)
  double variable_box = 10.0;        // m, bound of every free variable around its initial value (TABV)
  int max_reallocations = 3;         // time re-allocations when over the limits (TABV reallocateTime <= 3)
  double feasibility_tolerance = 0.05;  // as EGO's check (ours for TABV)
  // When the optimised trajectory collides or exceeds the limits, return the fit of the
  // collision-free front-end path instead (ours, as AgPlanner; TABV fails the replan).
  bool fallback_to_front_end = true;
  GroundJudge ground_judge{};        // threshold / hysteresis (ground height set at plan())
  BaselineBodyParams body{};
  TrajectoryYawOptions yaw{};
  Status validate() const;
};

// ---- astar --------------------------------------------------------------------------------
// HDF has no public code (planner-spec §4.4); TABV's benchmark mode and HE-Nav's
// astar/aerial_penalty give the penalty; the rest is ours.
struct HENAV_API AstarPlannerParams {
  double step = 0.1;             // m lattice (the map resolution; TABV's benchmark A* uses 0.2)
  // Step cost = length * (1 + [aerial] * (aerial_weight + aerial_penalty * h / barrier_max)),
  // h = height above the ground height: flying costs more per metre, the more the higher.
  double aerial_weight = 1.0;    // ours: a flown metre costs at least twice a driven one (HDF's "extra energy cost")
  double aerial_penalty = 2.0;   // HE-Nav / TABV astar/aerial_penalty
  double barrier_max = 2.0;      // m (TABV)
  // true (HDF's idea): the penalty accumulates per metre flown. false: TABV's rule, the node's
  // penalty aerial_weight + aerial_penalty * h / barrier_max replaces the parent's (a state cost).
  bool accumulate_penalty = true;
  double tie_breaker = 1.0001;   // heuristic factor (EGO dyn_a_star)
  double margin = 3.0;           // m around the start/goal box (xy) searched
  std::size_t max_nodes = 8'000'000;  // memory guard on the box
  double max_search_ms = 0.0;    // extra limit per search; 0 = only the Termination
  bool shortcut = true;          // line-of-sight shortcut within each mode run (ours; HDF unknown)
  // Extra clearance (m) of the searched and shortcut path beyond the final check's body (ours):
  // the lattice and the shortcut use the footprint box grown by body.body_margin + clearance,
  // so the B-spline through the path has room to deviate from it; when nothing is found with
  // it (the goal or a passage needs the whole width), the search is repeated with 0.
  double clearance = 0.05;
  // Largest change of the velocity vector (m/s) where the path turns (ours): a vertex with turn
  // angle th is passed at min(cruise, corner_speed_change / (2 sin(th / 2))), sharp corners
  // nearly at rest, so the spline follows the polyline within the limits; scaled down with
  // cruise_speed by each re-fit. 0: the older rule (speed down to 20 % at 90 degrees).
  double corner_speed_change = 0.6;
  double cruise_speed = 1.0;     // fraction of max_vel of the time parameterisation (ours)
  double accel = 0.5;            // fraction of max_acc of the speed profile (ours)
  double feasibility_tolerance = 0.05;  // as EGO's check
  // Re-fits (ours): over the limits -> slower (cruise, accel and corner speeds x 0.75); cutting a
  // corner into an obstacle -> also denser knots (ts / 1.5).
  int max_refits = 4;
  double start_relax_radius = 0.3;  // m: near the start the body itself is checked, not its footprint square (ours)
  GroundJudge ground_judge{};    // threshold / hysteresis (ground height set at plan())
  double floor_height = 0.0;     // m
  BaselineBodyParams body{};
  TrajectoryYawOptions yaw{};
  Status validate() const;
};

HENAV_API std::unique_ptr<LocalPlanner> make_ego_planner(const EgoPlannerParams& params = {});
HENAV_API std::unique_ptr<LocalPlanner> make_esdf_planner(const EsdfPlannerParams& params = {});
HENAV_API std::unique_ptr<LocalPlanner> make_astar_planner(const AstarPlannerParams& params = {});

}  // namespace henav::plan

// ---- cost terms of the ESDF baseline's optimiser (TABV / Fast-Planner bspline_optimizer) -----

namespace henav::plan {

// ESDF distance (TABV / FP calcDistanceCost): for every control point from `order` on,
// J += (d - dist0)^2 where the trilinear ESDF distance d < dist0; gradient 2 (d - dist0) grad d.
// The field is not owned and must outlive evaluate(). No allocation.
class HENAV_API EsdfDistanceCost final : public CostTerm {
 public:
  explicit EsdfDistanceCost(double weight = 5.0, double dist0 = 0.4) : CostTerm(weight), dist0_(dist0) {}
  std::string_view name() const noexcept override { return "esdf_distance"; }
  void set_field(const map::Esdf* esdf) noexcept { esdf_ = esdf; }
  double dist0() const noexcept { return dist0_; }

 protected:
  double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) override;

 private:
  double dist0_ = 0.4;
  const map::Esdf* esdf_ = nullptr;
};

// Feasibility in TABV / FP's squared form, per axis: velocity v_i = (Q_{i+1} - Q_i) / ts:
// (v^2 - v_max^2)^2 where v^2 > v_max^2; acceleration a_i = (Q_{i+2} - 2 Q_{i+1} + Q_i) / ts^2:
// (a^2 - a_max^2)^2 where exceeded. Limits and ts from the CostContext. No allocation.
class HENAV_API SquaredFeasibilityCost final : public CostTerm {
 public:
  explicit SquaredFeasibilityCost(double weight = 1e-5) : CostTerm(weight) {}
  std::string_view name() const noexcept override { return "squared_feasibility"; }

 protected:
  double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) override;
};

// End point (TABV / FP calcEndpointCost): J = |(Q_{n-3} + 4 Q_{n-2} + Q_{n-1}) / 6 - goal|^2,
// used when the search did not reach the goal (the last points are then free). No allocation.
class HENAV_API EndpointCost final : public CostTerm {
 public:
  explicit EndpointCost(double weight = 0.01) : CostTerm(weight) {}
  std::string_view name() const noexcept override { return "endpoint"; }
  void set_goal(const Eigen::Vector3d& g) noexcept { goal_ = g; }

 protected:
  double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) override;

 private:
  Eigen::Vector3d goal_ = Eigen::Vector3d::Zero();
};

}  // namespace henav::plan
