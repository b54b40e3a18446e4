#pragma once
// LocalPlanner: one replan from a start state to a (local) goal on the narrow map interface. The
// replanner, the Pipeline and the trial harness hold planners through this interface, so AG-Planner
// (AgPlanner) and the baselines (baselines.hpp: ego, esdf, astar) run in the same loop.
//
// Contract for every implementation:
//  * plan() never throws for planning outcomes; InvalidInput for a bad problem, the other
//    PlanStatus values for what happened. The trajectory is usable when has_path(status).
//  * timings.total_ms is the whole call (EGO's planning time: front end + optimisation +
//    refinement). Map preparation the call needed (an ESDF rebuild) is inside total_ms and also
//    reported apart in timings.map_prep_ms.
//  * notify_map_updated() is called after each map update; planners that keep derived map data
//    (an ESDF) mark it stale there. The default does nothing.
//  * Not thread-safe; one instance per thread.
#include <string>
#include <string_view>

#include "henav/export.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/plan/optimizer.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/status.hpp"
#include "henav/plan/termination.hpp"
#include "henav/plan/trajectory.hpp"

namespace henav::plan {

struct PlanTimings {
  double front_end_ms = 0.0;
  double optimize_ms = 0.0;  // rebound stage (guide A*, pairs, L-BFGS, restarts)
  double refine_ms = 0.0;    // time re-allocation + refinement
  double map_prep_ms = 0.0;  // derived map data this call rebuilt (ESDF); 0 for ESDF-free planners
  double total_ms = 0.0;     // whole plan() call, including the fit, the final checks and map_prep_ms
};

struct PlanResult {
  PlanStatus status = PlanStatus::InvalidInput;
  std::string message;
  Trajectory trajectory;       // usable when has_path(status)
  PlanTimings timings;
  SearchStats search;          // front end (empty for planners without a kinodynamic search)
  OptimizeSummary optimize;    // back end (status InvalidInput when it did not run)
  bool used_fallback = false;  // the trajectory is the fit of the front-end path, not the optimised one
  bool front_end_reached_goal = false;
};

class HENAV_API LocalPlanner {
 public:
  virtual ~LocalPlanner();
  // Short method name used in trial records ("ag", "ego", "esdf", "astar").
  virtual std::string_view name() const = 0;
  // start_time: absolute time stamped on the trajectory (its t = 0).
  virtual PlanResult plan(const PlanningProblem& problem, const Termination& termination = Termination::never(),
                          double start_time = 0.0) = 0;
  virtual void notify_map_updated() {}
};

}  // namespace henav::plan
