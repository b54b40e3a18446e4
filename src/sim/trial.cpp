// run_trial: one seeded closed-loop trial in simulated time (docs/sim.md, "Trials").
#include "henav/sim/trial.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/pipeline.hpp"
#include "henav/plan/baselines.hpp"
#include "henav/plan/energy.hpp"
#include "henav/plan/replanner.hpp"
#include "henav/plan/snapshot.hpp"
#include "henav/sim/report.hpp"
#include "henav/sim/rng.hpp"
#include "henav/sim/world_gen.hpp"

namespace henav::sim {
namespace {

bool finite_pos(double x) { return std::isfinite(x) && x > 0.0; }

// report.hpp's percentile, 0 for no values (a record's times are 0 when nothing was timed).
double quantile(const std::vector<double>& v, double q) { return v.empty() ? 0.0 : percentile(v, q); }

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

std::string fmt_point(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f, %.2f)", p.x(), p.y(), p.z());
  return buf;
}

// The planner of a method. Empty: the Pipeline's AgPlanner.
std::function<std::unique_ptr<plan::LocalPlanner>()> planner_factory(Method m) {
  switch (m) {
    case Method::Henav:
    case Method::Ag:
      return {};
    case Method::Ego:
      return [] { return plan::make_ego_planner(); };
    case Method::Esdf:
      return [] { return plan::make_esdf_planner(); };
    case Method::Astar:
      return [] { return plan::make_astar_planner(); };
  }
  throw Error(ErrorCode::InvalidArgument, "unknown method", "run_trial");
}

}  // namespace

std::string_view to_string(Method method) noexcept {
  switch (method) {
    case Method::Henav: return "henav";
    case Method::Ag: return "ag";
    case Method::Ego: return "ego";
    case Method::Esdf: return "esdf";
    case Method::Astar: return "astar";
  }
  return "";
}

std::optional<Method> parse_method(std::string_view name) noexcept {
  for (Method m : {Method::Henav, Method::Ag, Method::Ego, Method::Esdf, Method::Astar})
    if (name == to_string(m)) return m;
  return std::nullopt;
}

Status TrialSpec::validate() const {
  if (!finite_pos(timeout_s)) return Status::failure("TrialSpec.timeout_s must be finite and > 0");
  if (max_failures_without_trajectory <= 0)
    return Status::failure("TrialSpec.max_failures_without_trajectory must be > 0");
  if (!finite_pos(goal_tolerance)) return Status::failure("TrialSpec.goal_tolerance must be finite and > 0");
  if (!finite_pos(camera_rate_hz)) return Status::failure("TrialSpec.camera_rate_hz must be finite and > 0");
  if (!finite_pos(control_rate_hz)) return Status::failure("TrialSpec.control_rate_hz must be finite and > 0");
  if (camera_rate_hz > control_rate_hz)
    return Status::failure("TrialSpec.camera_rate_hz must not exceed control_rate_hz (sensing runs in control steps)");
  if (!(std::isfinite(tracking_noise_m) && tracking_noise_m >= 0.0))
    return Status::failure("TrialSpec.tracking_noise_m must be finite and >= 0");
  if (to_string(method).empty()) return Status::failure("TrialSpec.method is not a known method");
  if (world == WorldKind::Custom && !custom_world)
    return Status::failure("TrialSpec.world: Custom needs custom_world");
  if (Status s = body.validate(); !s) return Status::failure("TrialSpec.body: " + s.message());
  if (Status s = energy.validate(); !s) return Status::failure("TrialSpec.energy: " + s.message());
  if (Status s = camera.validate(); !s) return Status::failure("TrialSpec.camera: " + s.message());
  for (const double t : snapshot_times)
    if (!(std::isfinite(t) && t >= 0.0)) return Status::failure("TrialSpec.snapshot_times must be finite and >= 0");
  return Status::ok();
}

TrialResult run_trial(const TrialSpec& spec) {
  if (Status s = spec.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "run_trial");

  const World world = spec.custom_world ? *spec.custom_world : generate_world(spec.world, spec.seed);

  TrialResult r;
  r.world = std::string(to_string(spec.custom_world ? world.kind() : spec.world));
  r.seed = spec.seed;
  r.method = std::string(to_string(spec.method));
  r.sensing = std::string(to_string(spec.sensing));

  PipelineOptions po;
  po.mode = PipelineMode::Stepped;
  po.body = spec.body;
  po.energy = spec.energy;
  po.control_rate_hz = spec.control_rate_hz;
  po.replanner.seed = derive_seed(spec.seed, 101);
  // The planner aims a bit inside the trial's tolerance, so "the planner reached its goal" means
  // "the robot is within goal_tolerance" under perfect tracking.
  const double plan_tolerance = std::max(0.05, std::min(spec.goal_tolerance, spec.goal_tolerance * 2.0 / 3.0));
  po.replanner.goal_tolerance = plan_tolerance;
  if (const Aabb& b = world.bounds(); spec.geofence && (b.min.head<2>().array() < b.max.head<2>().array()).all())
    po.replanner.geofence = plan::Geofence{b.min.head<2>(), b.max.head<2>()};
  po.planner_factory = planner_factory(spec.method);
  std::string snapshot_error;
  if (!spec.snapshot_times.empty()) {
    po.replanner.on_plan = [&spec, &r, &snapshot_error, last = -1.0, k = 0](const plan::PlanningProblem& pb,
                                                                        double now) mutable {
      const bool wanted = std::any_of(spec.snapshot_times.begin(), spec.snapshot_times.end(),
                                      [now](double t) { return std::abs(now - t) < 1e-3; });
      if (!wanted || !snapshot_error.empty()) return;
      k = now == last ? k + 1 : 0;
      last = now;
      char stamp[48];
      std::snprintf(stamp, sizeof stamp, "-t%.2f-%d.plansnap", now, k);
      const std::string path =
          spec.snapshot_dir + "/" + r.world + "-" + std::to_string(r.seed) + "-" + r.method + "-" + r.sensing + stamp;
      try {
        plan::PlanSnapshot::capture(pb, now).save(path);
        r.snapshots.push_back(path);
      } catch (const std::exception& e) {
        snapshot_error = e.what();  // thrown after the step (not through the pipeline's threads)
      }
    };
  }
  po.timing_history = static_cast<std::size_t>(spec.timeout_s * spec.control_rate_hz) + 16;
  std::string notes;
  if (spec.method == Method::Henav) {
    po.weights_path = spec.weights_path.empty() ? kDefaultWeights : spec.weights_path;
    po.prediction_support_cells = spec.prediction_support_cells;
    if (po.weights_path == kNoWeights) notes = "no network weights: ran without predictions";
  }
  po.max_queued_inputs = 4;
  Pipeline pipe(po);  // throws for unusable weights

  plan::Goal goal;
  goal.p = world.goal();
  goal.tolerance = plan_tolerance;
  if (Status s = pipe.set_goal(goal); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "run_trial");

  DepthCameraOptions cam_opt = spec.camera;
  if (cam_opt.seed == 0) cam_opt.seed = derive_seed(spec.seed, 102);
  DepthCamera camera(cam_opt);
  DepthFrame frame;
  // The pixels the Pipeline reads (LocalMap::insert_depth_image: every pixel_skip-th from
  // depth_margin; the network, when it runs: every pixel_skip-th from 0). Only those are
  // rendered; the others would be ignored anyway, so the trial is the same as with full frames.
  std::vector<bool> use_col(static_cast<std::size_t>(cam_opt.intrinsics.width), false);
  std::vector<bool> use_row(static_cast<std::size_t>(cam_opt.intrinsics.height), false);
  {
    const int skip = std::max(1, po.map.pixel_skip), margin = std::max(0, po.map.depth_margin);
    const bool network = pipe.status().network_active;
    auto mark = [&](std::vector<bool>& use) {
      const int n = static_cast<int>(use.size());
      for (int i = margin; i < n - margin; i += skip) use[static_cast<std::size_t>(i)] = true;
      if (network)
        for (int i = 0; i < n; i += skip) use[static_cast<std::size_t>(i)] = true;
    };
    mark(use_col);
    mark(use_row);
  }
  Rng noise(derive_seed(spec.seed, 103));

  const Pose start_pose = world.start_pose();
  plan::State odom;
  odom.p = world.start();
  odom.yaw = std::atan2(start_pose.rotation(1, 0), start_pose.rotation(0, 0));
  odom.mode = plan::Mode::Ground;

  const double dt = 1.0 / spec.control_rate_hz;
  const auto max_steps = static_cast<long>(std::ceil(spec.timeout_s * spec.control_rate_hz - 1e-9));
  std::vector<plan::TimedMode> modes;
  modes.reserve(static_cast<std::size_t>(max_steps) + 2);
  modes.push_back({0.0, odom.mode});
  if (spec.record_path) r.path.push_back({0.0, odom.p, *odom.yaw, odom.mode});
  std::vector<Eigen::Vector3d> pts;  // truth sensing: the scan's points
  long frames = 0;
  double end_t = 0.0;
  std::string outcome;

  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * dt;
    // Sensing at camera_rate_hz: frame n is due at n / rate.
    if (t + 1e-9 >= static_cast<double>(frames) / spec.camera_rate_hz) {
      const Pose body = Pose::from_xyz_yaw(odom.p, odom.yaw.value_or(0.0));
      if (spec.sensing == Sensing::Camera) {
        camera.render_pixels(world, body, frame, use_col, use_row);
        pipe.add_depth_image(frame.depth, cam_opt.intrinsics, frame.camera_to_world, t);
      } else {
        const TruthScan scan = truth_points(world, body);
        pts.clear();  // reused across frames
        pts.reserve(scan.points.size());
        for (const auto& lp : scan.points) pts.push_back(lp.position);
        pipe.add_point_cloud(pts, odom.p, t);
      }
      ++frames;
    }
    pipe.set_odometry(odom, t);
    const PipelineStep step = pipe.step(t);
    if (!snapshot_error.empty()) throw Error(ErrorCode::IoError, snapshot_error, "TrialSpec.snapshot_dir");
    if (spec.record_plans)
      for (const plan::PlanAttempt& a : step.replan.attempts) r.plans.push_back({t, a});

    // The robot follows the setpoint of the next control instant.
    const double tn = static_cast<double>(k + 1) * dt;
    const plan::Setpoint sp = pipe.setpoint(tn);
    Eigen::Vector3d p = sp.p;
    if (spec.tracking_noise_m > 0.0) {
      p.x() += spec.tracking_noise_m * noise.normal();
      p.y() += spec.tracking_noise_m * noise.normal();
      // On wheels the height is the floor's; only an aerial robot wobbles vertically.
      // The floor holds it up: a take-off starts at floor height, and noise there must not count
      // as a crash into the floor.
      if (sp.mode == plan::Mode::Aerial)
        p.z() = std::max(p.z() + spec.tracking_noise_m * noise.normal(), std::min(sp.p.z(), spec.body.half_height()));
    }
    r.path_length_m += (p - odom.p).norm();
    odom = plan::to_state(sp);
    odom.p = p;
    modes.push_back({tn, sp.mode});
    if (spec.record_path) r.path.push_back({tn, p, sp.yaw, sp.mode});
    end_t = tn;

    if (world.collides(spec.body, Pose::from_xyz_yaw(p, sp.yaw))) {
      r.collided = true;
      r.collision_point = p;
      outcome = "collided at " + fmt_point(p) + fmt(", t = %.2f s", tn);
      break;
    }
    const double to_goal = (p - world.goal()).norm();
    if (to_goal <= spec.goal_tolerance) {
      r.success = true;
      outcome = "reached the goal" + fmt(" at t = %.2f s", tn) + fmt(" (%.2f m from it)", to_goal);
      break;
    }
    const PipelineStatus st = pipe.status();
    if (st.goal_reached && st.state == plan::ReplanState::WaitTarget && sp.v.norm() < 1e-6) {
      outcome = "stopped " + fmt("%.2f m from the goal", to_goal) + fmt(" at t = %.2f s", tn) +
                " (the planner's goal is not reachable within the tolerance)";
      break;
    }
    if (!st.has_trajectory && st.replanner.new_trajectories == 0 &&
        st.replanner.failures >= spec.max_failures_without_trajectory) {
      outcome = "the planner failed " + std::to_string(st.replanner.failures) +
                " times without producing a trajectory, last plan " +
                std::string(plan::to_string(st.last_plan_status)) +
                (st.last_plan_message.empty() ? std::string() : ": " + st.last_plan_message);
      break;
    }
    if (k + 1 >= max_steps) {
      r.timed_out = true;
      outcome = "timeout after " + fmt("%.1f s", tn) + fmt(", %.2f m from the goal", to_goal) + ", state " +
                std::string(plan::to_string(st.state)) + ", last plan " +
                std::string(plan::to_string(st.last_plan_status)) +
                (st.last_plan_message.empty() ? std::string() : ": " + st.last_plan_message);
      break;
    }
  }

  const plan::EnergyBreakdown e = plan::energy_breakdown(spec.energy, modes);
  r.move_time_s = end_t;
  r.fly_time_s = e.fly_time_s;
  r.drive_time_s = e.drive_time_s;
  r.energy_j = e.total_j();
  r.mode_switches = e.takeoffs + e.landings;

  const PipelineStatus st = pipe.status();
  r.replans = st.replanner.plan_calls;
  const PipelineTimingSamples ts = pipe.timing_samples();
  r.plan_ms_median = quantile(ts.plan_ms, 0.5);
  r.plan_ms_p95 = quantile(ts.plan_ms, 0.95);
  if (spec.method == Method::Esdf) r.esdf_ms_median = quantile(ts.map_prep_ms, 0.5);
  r.map_ms_median = quantile(ts.map_ms, 0.5);
  r.ssc_ms_median = quantile(ts.ssc_ms, 0.5);
  r.message = outcome;
  if (!notes.empty()) r.message += "; " + notes;
  if (st.input_errors > 0) r.message += "; sensor input errors: " + st.last_error;
  return r;
}

}  // namespace henav::sim
