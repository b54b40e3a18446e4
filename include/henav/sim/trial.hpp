#pragma once
// Trials (issue 5 §2): one seeded world, start, goal and method, run in simulated time. The
// camera (or truth sensing) renders at 30 Hz from the robot's pose, the Pipeline plans, the
// robot follows the setpoints (perfect tracking by default, optional seeded tracking noise),
// until the goal is reached (within goal_tolerance), the robot body collides with the true
// world (FCL against the primitives), or the timeout. Deterministic: the same spec gives the
// same result, whatever the wall-clock speed of the machine (the Pipeline runs in stepped mode).
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "henav/core/robot_body.hpp"
#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/pipeline.hpp"
#include "henav/plan/energy.hpp"
#include "henav/plan/replanner.hpp"
#include "henav/plan/status.hpp"
#include "henav/sim/depth_camera.hpp"
#include "henav/sim/world.hpp"

namespace henav::sim {

// The methods compared side by side (issue 5 §3).
enum class Method : std::uint8_t {
  Henav = 0,  // AG-Planner + the network's predictions in the map
  Ag,         // AG-Planner without predictions (the paper's ablation row)
  Ego,        // EGO-Planner behaviour: rebound optimisation, no ground preference, flight everywhere
  Esdf,       // TABV/AGRNav-like: kinodynamic search, non-accumulating aerial penalty, ESDF cost
  Astar       // geometric A* with an aerial penalty, no optimisation (HDF-style)
};

HENAV_API std::string_view to_string(Method method) noexcept;
// "henav", "ag", "ego", "esdf", "astar"; empty when unknown.
HENAV_API std::optional<Method> parse_method(std::string_view name) noexcept;

struct HENAV_API TrialSpec {
  WorldKind world = WorldKind::Room;
  std::uint64_t seed = 1;
  Method method = Method::Henav;
  Sensing sensing = Sensing::Camera;
  double timeout_s = 60.0;          // simulated seconds
  double goal_tolerance = 0.3;      // m
  double camera_rate_hz = 30.0;
  double control_rate_hz = 100.0;   // setpoint / replanner update rate
  double tracking_noise_m = 0.0;    // stddev of seeded position noise added to each setpoint (0 = perfect)
  std::string weights_path;         // network weights for Method::Henav: empty = the shipped model
                                    // (PipelineOptions' "default"), "none" = without, or a .hnw path
  int prediction_support_cells = PipelineOptions{}.prediction_support_cells;  // for Method::Henav (-1: all)
  bool record_path = true;          // keep TrialResult::path (for pictures)
  bool record_plans = false;        // keep TrialResult::plans (every plan() call; henav sim --trace)
  // Ends the trial (failed, not timed out) when the planner has failed this many calls and never
  // produced a trajectory: a method that cannot plan from the start would otherwise replan at
  // the control rate until the timeout (ours; 300 = 3 s of updates at 100 Hz).
  int max_failures_without_trajectory = 300;
  // Plans stay inside the world's x-y bounds (ReplannerParams::geofence), as the original
  // planners stayed inside their fixed map; without it the robot can leave a corridor by its
  // open end and fly round the outside of its side walls. Not applied to a world whose bounds
  // are empty. Off by default: with it the robot flies almost all of the corridor (88 % success,
  // 20 kJ per success against 98 % and 10.7 kJ without; docs/sim.md).
  bool geofence = false;
  // Additions (defaults keep the fields above the whole story):
  // A hand-made world used instead of generate_world(world, seed); required when world is Custom.
  // Its start and goal are the trial's.
  std::optional<World> custom_world;
  RobotBody body{};                 // the robot (planner body and FCL truth collision)
  plan::EnergyModel energy{};       // energy_j integrates this over the executed motion
  DepthCameraOptions camera{};      // camera sensing (its seed 0 = derived from `seed`)
  // Plan calls to freeze (plan::PlanSnapshot; `henav sim --snapshot-at`): every call of an update
  // within 1 ms of one of these simulated times (`t` of a --trace line) is written to
  // snapshot_dir as <world>-<seed>-<method>-<sensing>-t<time>-<k>.plansnap, k counting the calls
  // of that update. An unwritable file ends the trial with Error(IoError).
  std::vector<double> snapshot_times;
  std::string snapshot_dir = ".";
  // Timeouts, rates and tolerances finite and > 0, camera_rate_hz <= control_rate_hz, noise >= 0,
  // a Custom world only with custom_world, valid body / energy / camera; the message names the field.
  Status validate() const;
};

// One executed sample of the robot's motion.
struct TrialSample {
  double t = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double yaw = 0.0;
  plan::Mode mode = plan::Mode::Ground;
};

// One plan() call during a trial (TrialSpec::record_plans): the simulated time of the update and
// what the replanner asked and got (plan::PlanAttempt).
struct TrialPlanEvent {
  double t = 0.0;
  plan::PlanAttempt attempt;
};

// Field names are the JSON keys of the trial record (issue 5 §2).
struct TrialResult {
  std::string world;    // "room", "corridor", "forest"
  std::uint64_t seed = 0;
  std::string method;   // "henav", "ag", "ego", "esdf", "astar"
  std::string sensing;  // "camera", "truth"
  bool success = false;
  bool collided = false;
  bool timed_out = false;
  double move_time_s = 0.0;
  double fly_time_s = 0.0;
  double drive_time_s = 0.0;
  double energy_j = 0.0;
  int mode_switches = 0;
  int replans = 0;
  double plan_ms_median = 0.0;
  double plan_ms_p95 = 0.0;
  double esdf_ms_median = 0.0;  // esdf method only (0 otherwise)
  double map_ms_median = 0.0;
  double ssc_ms_median = 0.0;   // 0 when the network did not run
  double path_length_m = 0.0;
  std::string message;          // why it ended, notes (e.g. "no network weights: ran without predictions")
  // Not part of the JSON record; for pictures.
  std::vector<TrialSample> path;
  std::optional<Eigen::Vector3d> collision_point;
  std::vector<TrialPlanEvent> plans;  // when TrialSpec::record_plans
  std::vector<std::string> snapshots;  // files written for TrialSpec::snapshot_times
};

// Runs one trial. Throws henav::Error(InvalidArgument) for a bad spec; every other outcome is in
// the result.
HENAV_API TrialResult run_trial(const TrialSpec& spec);

}  // namespace henav::sim
