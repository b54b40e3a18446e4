#pragma once
// henav::Pipeline: the small facade a robot integrator uses (issue 5 §1, docs/pipeline.md).
//
//   henav::PipelineOptions opt;                 // defaults: map, AgPlanner, paper energy model
//   henav::Pipeline nav(opt);                   // threaded mode: perception + planning threads start
//   nav.add_depth_image(depth, intrinsics, camera_to_world, stamp);   // or add_point_cloud(...)
//   nav.set_odometry(state, stamp);
//   nav.set_goal(goal);
//   henav::plan::Setpoint sp = nav.setpoint(nav.now());              // p, v, a, yaw, mode
//   henav::PipelineStatus st = nav.status();    // replan state, last plan status, goal reached, counters
//
// Two modes:
//  * Threaded (default, for robots): a perception thread fuses queued sensor data into the map
//    (and runs the network when there is one); a control thread runs the replanner update at
//    control_rate_hz on the options' clock. stop() (and the destructor) stop and join both;
//    start() starts them again (the map, the replanner and the goal are kept).
//  * Stepped (no threads, deterministic; trials use it): the caller calls step(now), which
//    processes every queued sensor input in arrival order and then runs one replanner update.
// Every public member function is thread-safe. setpoint() never waits for a plan: it samples the
// last published trajectory under a short lock.
//
// The map is shared by the two threads through a reader/writer lock: fusion takes it
// exclusively for the insert only (the network runs outside the lock); the replanner update
// holds it shared. Sensor data are checked when they are added (throwing henav::Error there);
// anything a worker thread still throws is caught, counted and reported in the status.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "henav/core/camera.hpp"
#include "henav/core/robot_body.hpp"
#include "henav/core/status.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/map/local_map.hpp"
#include "henav/plan/energy.hpp"
#include "henav/plan/local_planner.hpp"
#include "henav/plan/replanner.hpp"
#include "henav/plan/trajectory.hpp"

namespace henav {

enum class PipelineMode : std::uint8_t { Threaded = 0, Stepped };

struct HENAV_API PipelineOptions {
  PipelineMode mode = PipelineMode::Threaded;
  map::LocalMapOptions map{};
  // Network weight file (LBSCNet, robot-local frame; docs/lbscnet-reference.md):
  //   ""        no network, the map and the planner run alone and the status says so;
  //   "none"    the same, said explicitly (kNoWeights);
  //   "default" the model shipped with henav (kDefaultWeights: models/lbscnet-robot-local.hnw,
  //             docs/model.md), found by default_weights_path(); the constructor throws
  //             Error(IoError) naming the places it looked when it is not there;
  //   a path    that .hnw file.
  // The library reads no file unless asked: an empty path stays "no network".
  std::string weights_path;
  // Replanner FSM and AgPlanner parameters. Its `body` is replaced by `body` below.
  plan::ReplannerParams replanner{};
  plan::EnergyModel energy{};
  // Builds the local planner (called once per Pipeline). Empty: an AgPlanner from
  // replanner.planner.
  std::function<std::unique_ptr<plan::LocalPlanner>()> planner_factory;
  RobotBody body{};
  double control_rate_hz = 100.0;  // replanner update rate in threaded mode (EGO FSM: 100 Hz)
  // Network runs at most this often (0: on every sensor input). Ours.
  double network_rate_hz = 0.0;
  // Predicted voxels farther than this many network cells (Chebyshev) from every voxel the
  // network's input showed occupied above the floor are not put in the map; -1 puts every new
  // voxel in (HE-Nav). Ours: the far ones are mostly wrong and block free space (docs/model.md,
  // "Which predictions the map gets").
  int prediction_support_cells = 1;
  // Sensor inputs waiting for the perception thread; beyond this the oldest is dropped (and
  // counted). Stepped mode drops the same way when the caller adds more between steps.
  std::size_t max_queued_inputs = 4;
  // Timing samples kept per series (oldest dropped); medians and p95s are over these.
  std::size_t timing_history = 4096;
  // Threaded mode's clock in seconds; sensor, odometry stamps and setpoint times use it. Empty:
  // std::chrono::steady_clock, seconds since its epoch.
  std::function<double()> clock;

  // The first bad field, by name (map, replanner, energy, body, rates).
  Status validate() const;
};

// PipelineOptions::weights_path values with a meaning of their own.
inline constexpr const char* kDefaultWeights = "default";
inline constexpr const char* kNoWeights = "none";
// File name of the shipped robot-local model (docs/model.md).
inline constexpr const char* kDefaultWeightsFile = "lbscnet-robot-local.hnw";

// Where the shipped model is looked for, in this order: the source checkout this library was
// built from (<source>/models/, so build trees work without installing) and the installed data
// directory (<prefix>/share/henav/models/).
HENAV_API std::vector<std::string> default_weights_candidates();
// The first candidate that exists; throws Error(IoError) listing the candidates when none does.
HENAV_API std::string default_weights_path();

struct PipelineStatus {
  PipelineMode mode = PipelineMode::Threaded;
  bool running = false;  // threads started (always false in stepped mode)
  plan::ReplanState state = plan::ReplanState::Init;
  plan::PlanStatus last_plan_status = plan::PlanStatus::InvalidInput;
  std::string last_plan_message;  // of the last update that planned
  bool has_goal = false;
  bool goal_reached = false;
  bool has_trajectory = false;
  bool network_active = false;
  std::string network_message;  // "no network: map and planner only" or "network: <config> (<path>)"
  std::string planner_name;     // LocalPlanner::name()
  std::string last_error;       // last exception caught in a worker (empty: none)
  std::uint64_t inputs_received = 0;
  std::uint64_t inputs_processed = 0;
  std::uint64_t inputs_dropped = 0;  // queue overflow
  std::uint64_t input_errors = 0;    // inputs whose processing threw
  std::uint64_t network_runs = 0;
  std::uint64_t odometry_received = 0;
  std::uint64_t updates = 0;         // replanner updates run
  std::size_t predicted_cells = 0;
  plan::ReplannerStats replanner{};  // plan calls, new trajectories, replans, failures, stops
};

struct TimingStat {
  std::size_t count = 0;  // samples seen in total (the history keeps the newest)
  double last = 0.0;
  double median = 0.0;  // over the kept history (interpolated quantile)
  double p95 = 0.0;
};

struct PipelineTimings {
  TimingStat map_ms;       // move_to + fusion of one sensor input
  TimingStat ssc_ms;       // one network run (empty without a network)
  TimingStat plan_ms;      // PlanTimings::total_ms of the last plan() of each update that planned
  TimingStat map_prep_ms;  // PlanTimings::map_prep_ms of the same calls (ESDF rebuilds)
};

// The kept samples themselves, oldest first.
struct PipelineTimingSamples {
  std::vector<double> map_ms, ssc_ms, plan_ms, map_prep_ms;
};

// What one step(now) did (stepped mode).
struct PipelineStep {
  std::size_t inputs_processed = 0;
  bool updated = false;  // false while no odometry has arrived
  plan::ReplanStep replan{};
};

class HENAV_API Pipeline {
 public:
  // Throws henav::Error(InvalidArgument) when options.validate() fails, and what
  // ssc::Lbscnet::load throws for a missing or bad weight file (IoError, BadMagic, ...).
  // Threaded mode starts its threads here.
  explicit Pipeline(PipelineOptions options = {});
  ~Pipeline();  // stop()
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  const PipelineOptions& options() const;
  // The clock in use (threaded mode: options.clock or the steady clock).
  double now() const;

  // Sensor input, queued for perception. Throws Error(InvalidArgument) when the image does not
  // match the intrinsics, Error(InvalidInput) for a non-finite pose, origin, point or stamp.
  void add_depth_image(const DepthImage& depth, const CameraIntrinsics& intrinsics, const Pose& camera_to_world,
                       double stamp);
  void add_point_cloud(const std::vector<Eigen::Vector3d>& world_points, const Eigen::Vector3d& sensor_origin,
                       double stamp);
  // The robot's state (body centre). Throws Error(InvalidInput) when not finite.
  void set_odometry(const plan::State& odometry, double stamp);
  // Replaces the goal (applied at the next update). Failure for a non-finite goal.
  Status set_goal(const plan::Goal& goal);

  // The setpoint of the last published trajectory at t; before any trajectory the last odometry
  // at rest (the origin before any odometry).
  plan::Setpoint setpoint(double t) const;
  // A copy of the current trajectory (empty before the first).
  plan::Trajectory trajectory() const;

  PipelineStatus status() const;
  PipelineTimings timings() const;
  PipelineTimingSamples timing_samples() const;

  // Threaded mode: start / stop the threads (idempotent). Throws Error(Unsupported) in stepped mode.
  void start();
  void stop();
  bool running() const;

  // Stepped mode: process the queued sensor inputs, then one replanner update at `now`. Throws
  // Error(Unsupported) in threaded mode.
  PipelineStep step(double now);

  // Runs f(map) with the map held shared (for pictures and tests; keep it short).
  void inspect_map(const std::function<void(const map::LocalMap&)>& f) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace henav
