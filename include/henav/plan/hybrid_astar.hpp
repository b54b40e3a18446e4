#pragma once
// HybridAStar: the energy-aware kinodynamic hybrid A* front end of AG-Planner (planner-spec.md
// §4, "What a faithful and strong C++ AG-Planner must do" item 3; HE-Nav paper §IV-A).
//
// Fast-Planner's kinodynamic A* (double integrator, constant-acceleration primitives, voxel
// hashing, OBVP heuristic, one-shot cubic to the goal, node pool) extended for an aerial-ground
// robot:
//  * Ground nodes lie on the floor (z = floor_height + body half height, vz = 0) and move as a
//    unicycle: (longitudinal acceleration, yaw rate) relative to the velocity heading, so the
//    robot never slides sideways. At rest (speed < stopped_speed) it may turn in place to one of
//    turn_in_place_headings headings, paying the rotation time.
//  * Aerial nodes use the 3D acceleration primitives.
//  * Take-off: aerial primitives with upward acceleration from a ground node. Landing: a cubic in
//    z down to the floor (vz = 0 at touch-down) from a low aerial node, accepted only where the
//    body fits on the floor there.
//  * The cost ACCUMULATES energy: each primitive adds w_energy * (mode power / drive power) *
//    duration, and each mode switch w_energy * switch energy / drive power (plus Fast-Planner's
//    (|u|^2 + w_time) * duration). tabv_compat gives TABV's non-accumulating 10 + 10 z penalty.
//
// Collision checking uses only map::OccupancyQuery::is_occupied_inflated (and state() when
// unknown_is_occupied). The robot body is checked, not just its centre: see
// HybridAStarParams::map_inflation_cells and body_margin.
//
// Memory: the node pool (pool_size nodes), the node hash table and the open-set heap are
// allocated in the constructor, the body-clearance caches (detail::BodyClearance) and the
// ground-distance field's arrays at the first search on a map of a new, larger size; search()
// allocates nothing for them afterwards (the heaps may grow past their reserved size, which is
// then kept). The pool's pages are touched only as searches first use them (4096 nodes, then
// doubling up to pool_size, within the reserved block): a fully touched pool is 20 MB, and
// faulting it in took ~100 ms per front end on the 2-core VM.
//
// Collision checks are lazy by default (lazy_collision_check): a child is checked when popped or
// when it competes for its voxel, which keeps exactly the nodes an eager check keeps. The returned
// SearchResult owns its vectors (one allocation each per call). One instance is not thread-safe;
// separate instances are independent.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/detail/body_clearance.hpp"
#include "henav/plan/energy.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/status.hpp"
#include "henav/plan/termination.hpp"

namespace henav::plan {

// Defaults: Fast-Planner kino_algorithm.xml (FP), HE-Nav launch (HE), TABV, or ours (measured or
// argued in docs/plan-frontend.md).
struct HybridAStarParams {
  // --- Search (Fast-Planner structure) ---
  double max_tau = 0.6;            // s, primitive duration (FP max_tau)
  int duration_samples = 1;        // durations k/n * max_tau, k = 1..n (FP time_res = 1 -> one)
  int accel_samples = 5;           // aerial: per axis in [-a_max, a_max] -> 5^3 = 125 (FP)
  int takeoff_accel_samples = 0;   // horizontal accelerations per axis of take-off primitives; 0 = accel_samples (ours)
  bool init_expansion = true;      // root also tries u = start.a for init_duration_samples durations (FP)
  double init_max_tau = 0.8;       // s (FP)
  int init_duration_samples = 20;  // (FP)
  double resolution = 0.1;         // m, voxel hashing (FP resolution_astar)
  bool use_time_dimension = false; // also hash by time index (FP dynamic mode)
  double time_resolution = 0.8;    // s (FP)
  // Heuristic = lambda_heu * (1 + tie_breaker) * OBVP cost: FP's formula, so the effective weight
  // is ~2 * lambda_heu (2 here; 10 with FP's 5.0, 6 with TABV's 3.0): not admissible.
  // A greedier weight drowns the accumulated energy in g and the search flies wherever flight
  // closes distance fastest; after a take-off each replan then flies on to its horizon instead
  // of landing (docs/plan-frontend.md, Heuristic, has the measurements: 5 -> 2 in session 3,
  // 2 -> 1 in session 8).
  double lambda_heu = 1.0;         // (ours, measured; FP 5.0)
  // Bounded search: after escalation_expansions expansions without a result the search starts
  // again with the weight multiplied by escalation_factor, up to max_lambda_heu (at most three
  // restarts with these defaults). Hard problems (dead ends, a long corridor) then finish as
  // greedily as FP's search instead of running for seconds; easy ones never restart. Restarting
  // (not re-keying the open set) matters: the nodes so far hold the search in the basin that
  // trapped it. 0 keeps lambda_heu fixed (ours, measured: docs/plan-frontend.md).
  std::size_t escalation_expansions = 2000;
  double escalation_factor = 2.5;  // 1 -> 2.5 -> 6.25 -> 12.5
  double max_lambda_heu = 12.5;
  double tie_breaker = 1.0001;     // (FP)
  double w_time = 10.0;            // time weight rho (FP)
  double horizon = 7.5;            // m; stop at this distance from the start when the goal is farther (HE)
  // Only at a horizon node half the horizon closer to the goal than the start (ours; false: any
  // node on the ring, FP, so a search blocked ahead may end behind the robot).
  bool horizon_towards_goal = true;
  int check_num = 5;               // minimum collision samples per primitive (FP); more are added so
                                   // consecutive samples are <= resolution / 2 apart
  std::size_t pool_size = 100000;  // nodes (FP allocate_num); running out gives PoolExhausted
  double max_search_time_ms = 0.0; // extra time limit per search; 0 = only the Termination
  // An open set that empties within this many expansions (the start boxed in closer than the
  // lattice's smallest step) is searched once more with primitives of half the duration (ours;
  // 0 = never).
  std::size_t boxed_in_expansions = 50;
  double near_end_distance = 1.0;  // m (Chebyshev) from the goal: try the one-shot (FP: 1/resolution voxels)
  bool shot_check_feasibility = true;  // reject shots over max_vel / max_acc (FP computes, never rejects)
  // Check a child's primitive for collision only when it is popped or competes for its voxel
  // (ours; same result as checking every child, far fewer checks). false: check every child.
  bool lazy_collision_check = true;
  // Heuristic bounds from the floor (ours; docs/plan-frontend.md "Ground-distance heuristic"),
  // when the goal is on the ground: a 2D Dijkstra over the floor cells the body can stand on,
  // from the goal, gives a ground node the driving distance around the obstacles, and a node
  // outside the goal's ground component its distance to it priced as flight (an overestimate
  // where it could drive part of the way; plus, on the ground, a take-off and a landing). Built
  // once a search has made ground_field_expansions expansions (0: at the start); the open set
  // is then re-keyed.
  bool ground_distance_heuristic = true;
  std::size_t ground_field_expansions = 300;

  // --- Energy (accumulated; HE-Nav paper §IV-A, planner-spec item 3) ---
  EnergyModel energy{};
  double w_energy = 10.0;          // cost per "drive-second" of energy (E / drive_power_w)
  // TABV baseline: non-accumulating state penalty flying_cost * z / barrier_max + flying_cost_base
  // on aerial nodes with z - ground >= ground_judge, replacing the parent's; no energy, no switch cost.
  bool tabv_compat = false;
  double tabv_flying_cost = 20.0;      // (TABV)
  double tabv_flying_cost_base = 10.0; // (TABV)
  double tabv_barrier_max = 2.0;       // m (TABV)

  // --- Ground and modes ---
  double floor_height = 0.0;       // m; ground height = floor_height + body.half_height()
  double ground_judge = 0.1;       // m above ground height: aerial (TABV, HE-Nav)
  double ground_hysteresis = 0.02; // m (ours), see GroundJudge
  bool allow_flight = true;        // false: a pure ground robot (2D mode)
  int ground_accel_samples = 5;    // longitudinal accelerations in [-a_max, a_max]
  int yaw_rate_samples = 5;        // yaw rates in [-max_yaw_rate, max_yaw_rate]
  double max_yaw_rate = 1.5;       // rad/s while driving (ours; also |speed * yaw_rate| <= a_max)
  double turn_in_place_rate = 1.5; // rad/s when turning at rest (ours)
  int turn_in_place_headings = 8;  // headings reachable by turning at rest (ours)
  double stopped_speed = 0.05;     // m/s: below, the robot counts as at rest (ours)
  double landing_max_height = 2.5; // m above ground height from which landing primitives are tried (ours)

  // --- Map ---
  bool unknown_is_occupied = false;  // false: unknown is free for search (EGO behaviour)
  // Within this horizontal distance (Chebyshev) of the start and above the driving body's top,
  // Unknown cells block the body (the start's own cells excepted): a forward camera never sees
  // what lies above or beside the robot, and climbs into that space hit rings it never saw.
  // When no path exists so, the search runs once more with unknown free (EGO). 0 = off. (ours)
  double unknown_near_radius = 1.5;  // m
  // The same rule for the cells a driving body meets too (from the floor up), so the robot also
  // drives only through seen space near the start (with the same fallback). Off by default: it
  // cut room collisions with an 8 Hz camera 4 -> 1 but dropped the corridor 98 -> 91 %
  // (docs/plan-frontend.md, "Seen ground near the start"). (ours)
  bool unknown_near_at_ground = false;
  // In flight (an aerial start) the rule covers the space from the driving body up, as for a
  // ground start. The forward camera never sees the floor below and just ahead, so a descent
  // near the start goes back over floor seen earlier, and in-flight replans turn round.
  // false: from the start's height less the body's half height up; measured worse (descents
  // into unseen obstacles: docs/plan-frontend.md, "Seen space below a flight"). (ours)
  bool unknown_near_below_in_flight = true;
  // Landings whose touchdown lies within unknown_near_radius of the start need the driving
  // body's box there seen (no Unknown cell), in the unknown-free fallback too: the camera never
  // sees the floor right below the robot. (ours)
  bool landing_needs_seen_floor = true;
  map::Predictions predictions = map::Predictions::Include;
  // Inflation of the map in whole cells (HE: 0.08 m -> 1 cell = 0.1 m). Must not exceed the map's
  // real inflation; the body check uses it to space its queries (0 = query every cell, slowest).
  int map_inflation_cells = 1;
  double body_margin = 0.02;         // m added to the body's footprint radius and half height (ours)
  // Where the body at any yaw does not fit, a box body may still fit turned to its heading (the
  // velocity's, or the ground heading): a 0.4 m robot passes a 0.7 m gap lengthwise, while the
  // any-yaw box (0.62 m across, the diagonal of the grown body) needs free cells about 0.7 m
  // wide. (ours; docs/plan-frontend.md, "Narrow gaps")
  bool heading_aware_body = true;
  // m added to the body's half-extents for the check at its heading on the ground (in the air:
  // body_margin). More than body_margin: the any-yaw box's slack (0.09 m each way at yaw 0) had
  // absorbed the camera map's misses near the floor; with body_margin there, corridor seed 7
  // drove into the corner of a 0.37 m wall. (ours)
  double ground_heading_margin = 0.07;
  // In the air the trajectory's yaw lags the velocity heading, so there the body is checked over
  // every yaw within this of the heading (rad; ours).
  double aerial_heading_tolerance = 0.25;

  HENAV_API Status validate() const;
};

// One analytic piece of a searched path.
enum class SegmentKind : std::uint8_t {
  Polynomial,  // p(t) = p0 + v0 t + c2 t^2 + c3 t^3 (constant acceleration: c3 = 0)
  Unicycle,    // ground: speed0 + accel_lon t (stops at 0), yaw0 + yaw_rate t, z = p0.z
};

struct HENAV_API PathSegment {
  SegmentKind kind = SegmentKind::Polynomial;
  Mode mode = Mode::Ground;
  double t0 = 0.0;        // s, start time on the path
  double duration = 0.0;  // s
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d v0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d c2 = Eigen::Vector3d::Zero();  // Polynomial
  Eigen::Vector3d c3 = Eigen::Vector3d::Zero();  // Polynomial
  double speed0 = 0.0;     // Unicycle, m/s >= 0
  double accel_lon = 0.0;  // Unicycle, m/s^2
  double yaw0 = 0.0;       // heading at the start (Unicycle), or the heading used at hover (Polynomial)
  double yaw_rate = 0.0;   // Unicycle, rad/s

  // State at local time tl in [0, duration] (clamped); sample.t = t0 + tl.
  PathSample evaluate(double tl) const;
  // Position only (the collision checks' hot path): same as evaluate(tl).p, no yaw / atan2.
  Eigen::Vector3d position(double tl) const;
  PathSample end() const { return evaluate(duration); }
};

struct SearchStats {
  std::size_t expansions = 0;       // nodes popped and expanded
  std::size_t nodes_allocated = 0;  // pool nodes used
  std::size_t body_checks = 0;      // body-clearance ranges evaluated on the map (cache misses)
  std::size_t lazy_checks = 0;      // primitives collision-checked lazily (on pop or on a voxel conflict)
  std::size_t lazy_rejected = 0;    // ... of which collided (the node was dropped)
  double time_ms = 0.0;             // wall time of search()
  double best_cost = 0.0;           // g of the returned path (incl. the shot)
  double lambda_heu = 0.0;          // heuristic weight the search ended with (escalations raise it)
  int escalations = 0;              // weight escalations (HybridAStarParams::escalation_expansions)
  bool shot = false;                // the path ends with the analytic one-shot
  bool reached_horizon = false;     // stopped at the horizon (ApproximateSuccess)
  bool unknown_near_fallback = false;  // no path kept out of unknown near the start: searched with unknown free
  bool boxed_in_retry = false;      // searched again with half-duration primitives (boxed_in_expansions)
  double ground_field_ms = 0.0;     // time spent on the ground-distance field (ground_distance_heuristic)
  double horizon = 0.0;             // m, the horizon used: params.horizon, or less where the line
                                    // to the goal leaves the map's bounds first
  EnergyBreakdown energy{};         // of the returned path (trajectory_energy at 0.05 s)
  double energy_j = 0.0;            // energy.total_j()
};

struct HENAV_API SearchResult {
  PlanStatus status = PlanStatus::InvalidInput;
  std::string message;
  // Node states along the path (segment boundaries), the start first and the end last. Empty
  // unless has_path(status).
  std::vector<PathSample> path;
  std::vector<PathSegment> segments;
  SearchStats stats;

  double duration() const { return segments.empty() ? 0.0 : segments.back().t0 + segments.back().duration; }
  // Samples every dt seconds from 0, plus the exact end. dt <= 0 or NaN gives the node states.
  std::vector<PathSample> sample(double dt) const;
  // The state at t from the analytic segments (t clamped to the path). Needs segments.
  PathSample at(double t) const;
};

class HENAV_API HybridAStar {
 public:
  // Throws henav::Error(InvalidArgument) when params.validate() fails. Allocates the pool.
  explicit HybridAStar(const HybridAStarParams& params = {});
  ~HybridAStar();
  HybridAStar(HybridAStar&&) noexcept;
  HybridAStar& operator=(HybridAStar&&) noexcept;
  HybridAStar(const HybridAStar&) = delete;
  HybridAStar& operator=(const HybridAStar&) = delete;

  const HybridAStarParams& params() const;

  // Never throws for planning outcomes; see PlanStatus. The problem's map is queried only
  // during the call.
  SearchResult search(const PlanningProblem& problem, const Termination& termination = Termination::never());

  // The body-clearance cache of the last search (bound to its map and body; valid while that
  // map is unchanged and alive). AgPlanner lends it to the back end so the optimiser's
  // configuration-space queries reuse the front end's answers.
  detail::BodyClearance& clearance();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace henav::plan
