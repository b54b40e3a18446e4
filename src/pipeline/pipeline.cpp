#include "henav/pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <thread>
#include <utility>

#include "henav/core/error.hpp"
#include "network.hpp"

namespace henav {
namespace {

using Clock = std::chrono::steady_clock;

double steady_seconds() {
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

bool finite3(const Eigen::Vector3d& v) { return v.allFinite(); }

bool finite_pose(const Pose& p) { return p.rotation.allFinite() && p.translation.allFinite(); }

// Interpolated quantile (q in [0, 1]) of unsorted values.
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  const double f = pos - static_cast<double>(lo);
  return v[lo] + f * (v[hi] - v[lo]);
}

// A bounded history of timing samples.
struct Series {
  std::deque<double> kept;
  std::size_t count = 0;
  double last = 0.0;
  void add(double v, std::size_t cap) {
    ++count;
    last = v;
    kept.push_back(v);
    while (kept.size() > cap) kept.pop_front();
  }
  TimingStat stat() const {
    TimingStat s;
    s.count = count;
    s.last = last;
    std::vector<double> v(kept.begin(), kept.end());
    s.median = quantile(v, 0.5);
    s.p95 = quantile(std::move(v), 0.95);
    return s;
  }
  std::vector<double> samples() const { return {kept.begin(), kept.end()}; }
};

struct SensorInput {
  bool is_depth = true;
  DepthImage depth;
  CameraIntrinsics intrinsics;
  Pose camera_to_world;
  std::vector<Eigen::Vector3d> points;  // world frame
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double stamp = 0.0;
};

// A key that changes whenever the replanner adopts another trajectory (new plans start at the
// update time; the emergency stop trajectory has its own start).
struct TrajKey {
  double start = std::numeric_limits<double>::quiet_NaN();
  double end = std::numeric_limits<double>::quiet_NaN();
  int points = -1;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  bool operator==(const TrajKey& o) const {
    return start == o.start && end == o.end && points == o.points && first == o.first;
  }
};

TrajKey key_of(const plan::Trajectory& t) {
  TrajKey k;
  k.start = t.start_time();
  k.end = t.end_time();
  k.points = t.spline().num_control_points();
  if (k.points > 0) k.first = t.spline().control_points().col(0);
  return k;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Options

Status PipelineOptions::validate() const {
  if (Status s = map.validate(); !s) return Status::failure("PipelineOptions.map: " + s.message());
  if (Status s = body.validate(); !s) return Status::failure("PipelineOptions.body: " + s.message());
  plan::ReplannerParams rp = replanner;
  rp.body = body;
  if (Status s = rp.validate(); !s) return Status::failure("PipelineOptions.replanner: " + s.message());
  if (Status s = energy.validate(); !s) return Status::failure("PipelineOptions.energy: " + s.message());
  if (!(std::isfinite(control_rate_hz) && control_rate_hz > 0.0))
    return Status::failure("PipelineOptions.control_rate_hz must be finite and > 0");
  if (!(std::isfinite(network_rate_hz) && network_rate_hz >= 0.0))
    return Status::failure("PipelineOptions.network_rate_hz must be finite and >= 0");
  if (prediction_support_cells < -1) return Status::failure("PipelineOptions.prediction_support_cells must be >= -1");
  if (max_queued_inputs < 1) return Status::failure("PipelineOptions.max_queued_inputs must be >= 1");
  if (timing_history < 1) return Status::failure("PipelineOptions.timing_history must be >= 1");
  return Status::ok();
}

// ------------------------------------------------------------------------------------------------
// Impl

struct Pipeline::Impl {
  explicit Impl(PipelineOptions o);

  PipelineOptions opt;
  std::function<double()> clock;

  // Inputs (in_m).
  mutable std::mutex in_m;
  std::condition_variable in_cv;  // perception: new input or stop
  std::condition_variable stop_cv;  // control: stop
  std::deque<SensorInput> queue;
  bool stop_req = false;
  bool have_odom = false;
  plan::State odom;
  double odom_stamp = 0.0;
  std::optional<plan::Goal> pending_goal;
  bool has_goal = false;
  std::uint64_t inputs_received = 0, inputs_dropped = 0, odometry_received = 0;

  // Map (map_m). The predictor is used by one perception call at a time (perc_m).
  mutable std::shared_mutex map_m;
  map::LocalMap local_map;
  std::atomic<std::uint64_t> map_version{0};
  std::mutex perc_m;
  std::unique_ptr<pipeline_detail::Predictor> predictor;
  double last_network_stamp = -std::numeric_limits<double>::infinity();

  // Control (ctrl_m): the replanner is touched only under it.
  std::mutex ctrl_m;
  std::unique_ptr<plan::Replanner> replanner;
  std::uint64_t seen_map_version = 0;

  // Output (out_m).
  mutable std::mutex out_m;
  std::shared_ptr<const plan::Trajectory> traj;
  TrajKey traj_key;
  PipelineStatus st;
  Series map_ms, ssc_ms, plan_ms, prep_ms;

  // Lifecycle (life_m).
  std::mutex life_m;
  std::thread perception_thread, control_thread;
  std::atomic<bool> running{false};

  // Queues one input for perception, dropping the oldest beyond max_queued_inputs.
  void enqueue(SensorInput&& in) {
    {
      std::lock_guard<std::mutex> lk(in_m);
      ++inputs_received;
      queue.push_back(std::move(in));
      while (queue.size() > opt.max_queued_inputs) {
        queue.pop_front();
        ++inputs_dropped;
      }
    }
    in_cv.notify_one();
  }
  void process(SensorInput& in);
  void process_guarded(SensorInput& in);
  bool update(double now, plan::ReplanStep* out);
  void perception_loop();
  void control_loop();
  void note_error(const std::string& what);
};

Pipeline::Impl::Impl(PipelineOptions o) : opt(std::move(o)), local_map(opt.map) {
  clock = opt.clock ? opt.clock : std::function<double()>(&steady_seconds);
  plan::ReplannerParams rp = opt.replanner;
  rp.body = opt.body;
  std::unique_ptr<plan::LocalPlanner> planner;
  if (opt.planner_factory) planner = opt.planner_factory();
  replanner = std::make_unique<plan::Replanner>(rp, std::move(planner));
  pipeline_detail::PredictorChoice pc = pipeline_detail::make_predictor(opt.weights_path, opt.prediction_support_cells);
  predictor = std::move(pc.predictor);
  st.mode = opt.mode;
  st.network_active = predictor != nullptr;
  st.network_message = pc.message;
  st.planner_name = std::string(replanner->planner().name());
}

void Pipeline::Impl::note_error(const std::string& what) {
  std::lock_guard<std::mutex> lk(out_m);
  st.last_error = what;
  ++st.input_errors;
}

void Pipeline::Impl::process(SensorInput& in) {
  std::lock_guard<std::mutex> perc(perc_m);
  const Eigen::Vector3d centre = in.is_depth ? in.camera_to_world.translation : in.origin;

  // The network, outside the map lock.
  std::vector<Eigen::Vector3d> predicted;
  bool ran_network = false;
  double ssc = 0.0;
  if (predictor && (opt.network_rate_hz <= 0.0 || in.stamp - last_network_stamp >= 1.0 / opt.network_rate_hz)) {
    const Clock::time_point t0 = Clock::now();
    Pose body_to_world;
    std::vector<Eigen::Vector3d> robot_points;
    if (in.is_depth) {
      body_to_world = in.camera_to_world * camera_to_body().inverse();
      const Pose cam_to_body = camera_to_body();
      const int skip = std::max(1, opt.map.pixel_skip);
      for (int v = 0; v < in.depth.height; v += skip)
        for (int u = 0; u < in.depth.width; u += skip) {
          const double d = in.depth.at(u, v);
          if (!(std::isfinite(d) && d >= opt.map.depth_min && d <= opt.map.depth_max)) continue;
          robot_points.push_back(cam_to_body.apply(in.intrinsics.ray(u, v) * d));
        }
    } else {
      double yaw = 0.0;
      {
        std::lock_guard<std::mutex> lk(in_m);
        if (have_odom && odom.yaw) yaw = *odom.yaw;
      }
      body_to_world = Pose::from_xyz_yaw(in.origin, yaw);
      const Pose world_to_body = body_to_world.inverse();
      robot_points.reserve(in.points.size());
      for (const auto& p : in.points) robot_points.push_back(world_to_body.apply(p));
    }
    predicted = predictor->predict(robot_points, body_to_world);
    ran_network = true;
    last_network_stamp = in.stamp;
    ssc = ms_since(t0);
  }

  const Clock::time_point t0 = Clock::now();
  std::size_t predicted_cells = 0;
  {
    std::unique_lock<std::shared_mutex> lk(map_m);
    local_map.move_to(centre);
    if (in.is_depth)
      local_map.insert_depth_image(in.depth, in.intrinsics, in.camera_to_world);
    else
      local_map.insert_point_cloud(in.points, in.origin);
    if (ran_network) local_map.insert_predictions(predicted, in.stamp);
    local_map.expire_predictions(in.stamp);
    predicted_cells = local_map.prediction_count();
  }
  const double fusion = ms_since(t0);
  map_version.fetch_add(1, std::memory_order_release);

  std::lock_guard<std::mutex> lk(out_m);
  ++st.inputs_processed;
  st.predicted_cells = predicted_cells;
  map_ms.add(fusion, opt.timing_history);
  if (ran_network) {
    ++st.network_runs;
    ssc_ms.add(ssc, opt.timing_history);
  }
}

void Pipeline::Impl::process_guarded(SensorInput& in) {
  try {
    process(in);
  } catch (const std::exception& e) {
    note_error(std::string("sensor input at t = ") + std::to_string(in.stamp) + ": " + e.what());
  }
}

// Caller holds ctrl_m.
bool Pipeline::Impl::update(double now, plan::ReplanStep* out) {
  plan::State o;
  std::optional<plan::Goal> goal;
  {
    std::lock_guard<std::mutex> lk(in_m);
    if (!have_odom) return false;
    o = odom;
    goal.swap(pending_goal);
  }
  if (goal) replanner->set_goal(*goal);  // checked in set_goal already
  const std::uint64_t version = map_version.load(std::memory_order_acquire);
  if (version != seen_map_version) {
    replanner->planner().notify_map_updated();
    seen_map_version = version;
  }
  plan::ReplanStep step;
  {
    std::shared_lock<std::shared_mutex> lk(map_m);
    step = replanner->update(now, o, local_map);
  }
  std::shared_ptr<const plan::Trajectory> fresh;
  bool has_traj = replanner->has_trajectory();
  TrajKey key;
  if (has_traj) key = key_of(replanner->trajectory());
  bool changed = false;
  {
    std::lock_guard<std::mutex> lk(out_m);
    changed = has_traj && !(key == traj_key);
  }
  if (changed) fresh = std::make_shared<const plan::Trajectory>(replanner->trajectory());

  std::lock_guard<std::mutex> lk(out_m);
  if (changed) {
    traj = std::move(fresh);
    traj_key = key;
  }
  ++st.updates;
  st.state = step.state;
  st.has_trajectory = has_traj;
  st.goal_reached = replanner->goal_reached();
  st.replanner = replanner->stats();
  if (step.planned) {
    st.last_plan_status = step.last_status;
    st.last_plan_message = step.message;
    plan_ms.add(step.timings.total_ms, opt.timing_history);
    prep_ms.add(step.timings.map_prep_ms, opt.timing_history);
  }
  if (out) *out = std::move(step);
  return true;
}

void Pipeline::Impl::perception_loop() {
  for (;;) {
    SensorInput in;
    {
      std::unique_lock<std::mutex> lk(in_m);
      in_cv.wait(lk, [&] { return stop_req || !queue.empty(); });
      if (stop_req) return;
      in = std::move(queue.front());
      queue.pop_front();
    }
    process_guarded(in);
  }
}

void Pipeline::Impl::control_loop() {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / opt.control_rate_hz));
  Clock::time_point next = Clock::now();
  for (;;) {
    {
      std::unique_lock<std::mutex> lk(in_m);
      if (stop_cv.wait_until(lk, next, [&] { return stop_req; })) return;
    }
    next += period;
    const Clock::time_point now = Clock::now();
    if (next < now) next = now;  // an update ran long: no burst of catch-up updates
    try {
      std::lock_guard<std::mutex> lk(ctrl_m);
      update(clock(), nullptr);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lk(out_m);
      st.last_error = std::string("replanner update: ") + e.what();
    }
  }
}

// ------------------------------------------------------------------------------------------------
// Pipeline

namespace {
PipelineOptions checked(PipelineOptions o) {
  if (Status s = o.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "PipelineOptions");
  return o;
}
}  // namespace

Pipeline::Pipeline(PipelineOptions options) : impl_(std::make_unique<Impl>(checked(std::move(options)))) {
  if (impl_->opt.mode == PipelineMode::Threaded) start();
}

Pipeline::~Pipeline() {
  if (impl_) stop();
}

const PipelineOptions& Pipeline::options() const { return impl_->opt; }

double Pipeline::now() const { return impl_->clock(); }

void Pipeline::add_depth_image(const DepthImage& depth, const CameraIntrinsics& intrinsics, const Pose& camera_to_world,
                               double stamp) {
  if (Status s = intrinsics.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "add_depth_image");
  if (depth.width != intrinsics.width || depth.height != intrinsics.height ||
      depth.depth.size() != static_cast<std::size_t>(depth.width) * static_cast<std::size_t>(depth.height))
    throw Error(ErrorCode::InvalidArgument, "depth image size does not match the intrinsics", "add_depth_image");
  if (!finite_pose(camera_to_world)) throw Error(ErrorCode::InvalidInput, "non-finite camera pose", "add_depth_image");
  if (!std::isfinite(stamp)) throw Error(ErrorCode::InvalidInput, "non-finite stamp", "add_depth_image");
  SensorInput in;
  in.is_depth = true;
  in.depth = depth;
  in.intrinsics = intrinsics;
  in.camera_to_world = camera_to_world;
  in.stamp = stamp;
  impl_->enqueue(std::move(in));
}

void Pipeline::add_point_cloud(const std::vector<Eigen::Vector3d>& world_points, const Eigen::Vector3d& sensor_origin,
                               double stamp) {
  if (!finite3(sensor_origin)) throw Error(ErrorCode::InvalidInput, "non-finite sensor origin", "add_point_cloud");
  if (!std::isfinite(stamp)) throw Error(ErrorCode::InvalidInput, "non-finite stamp", "add_point_cloud");
  for (std::size_t i = 0; i < world_points.size(); ++i)
    if (!finite3(world_points[i]))
      throw Error(ErrorCode::InvalidInput, "non-finite point " + std::to_string(i), "add_point_cloud");
  SensorInput in;
  in.is_depth = false;
  in.points = world_points;
  in.origin = sensor_origin;
  in.stamp = stamp;
  impl_->enqueue(std::move(in));
}

void Pipeline::set_odometry(const plan::State& odometry, double stamp) {
  if (!finite3(odometry.p) || !finite3(odometry.v) || !finite3(odometry.a) ||
      (odometry.yaw && !std::isfinite(*odometry.yaw)) || !std::isfinite(stamp))
    throw Error(ErrorCode::InvalidInput, "non-finite odometry", "set_odometry");
  std::lock_guard<std::mutex> lk(impl_->in_m);
  impl_->odom = odometry;
  impl_->odom_stamp = stamp;
  impl_->have_odom = true;
  ++impl_->odometry_received;
}

Status Pipeline::set_goal(const plan::Goal& goal) {
  if (!finite3(goal.p) || !std::isfinite(goal.tolerance))
    return Status::failure("Pipeline::set_goal: goal position and tolerance must be finite");
  std::lock_guard<std::mutex> lk(impl_->in_m);
  impl_->pending_goal = goal;
  impl_->has_goal = true;
  return Status::ok();
}

plan::Setpoint Pipeline::setpoint(double t) const {
  std::shared_ptr<const plan::Trajectory> tr;
  {
    std::lock_guard<std::mutex> lk(impl_->out_m);
    tr = impl_->traj;
  }
  if (tr) return tr->sample(t);
  plan::Setpoint s;
  s.t = t;
  std::lock_guard<std::mutex> lk(impl_->in_m);
  if (impl_->have_odom) {
    s.p = impl_->odom.p;
    s.mode = impl_->odom.mode;
    s.yaw = impl_->odom.yaw.value_or(0.0);
  }
  return s;
}

plan::Trajectory Pipeline::trajectory() const {
  std::lock_guard<std::mutex> lk(impl_->out_m);
  return impl_->traj ? *impl_->traj : plan::Trajectory();
}

PipelineStatus Pipeline::status() const {
  const Impl& I = *impl_;
  PipelineStatus s;
  {
    std::lock_guard<std::mutex> lk(I.out_m);
    s = I.st;
  }
  {
    std::lock_guard<std::mutex> lk(I.in_m);
    s.inputs_received = I.inputs_received;
    s.inputs_dropped = I.inputs_dropped;
    s.odometry_received = I.odometry_received;
    s.has_goal = I.has_goal;
  }
  s.running = I.running.load();
  return s;
}

PipelineTimings Pipeline::timings() const {
  std::lock_guard<std::mutex> lk(impl_->out_m);
  PipelineTimings t;
  t.map_ms = impl_->map_ms.stat();
  t.ssc_ms = impl_->ssc_ms.stat();
  t.plan_ms = impl_->plan_ms.stat();
  t.map_prep_ms = impl_->prep_ms.stat();
  return t;
}

PipelineTimingSamples Pipeline::timing_samples() const {
  std::lock_guard<std::mutex> lk(impl_->out_m);
  PipelineTimingSamples t;
  t.map_ms = impl_->map_ms.samples();
  t.ssc_ms = impl_->ssc_ms.samples();
  t.plan_ms = impl_->plan_ms.samples();
  t.map_prep_ms = impl_->prep_ms.samples();
  return t;
}

void Pipeline::start() {
  Impl& I = *impl_;
  if (I.opt.mode != PipelineMode::Threaded)
    throw Error(ErrorCode::Unsupported, "start() needs PipelineMode::Threaded; call step(now) in stepped mode");
  std::lock_guard<std::mutex> life(I.life_m);
  if (I.running.load()) return;
  {
    std::lock_guard<std::mutex> lk(I.in_m);
    I.stop_req = false;
  }
  I.perception_thread = std::thread([&I] { I.perception_loop(); });
  try {
    I.control_thread = std::thread([&I] { I.control_loop(); });
  } catch (...) {
    {
      std::lock_guard<std::mutex> lk(I.in_m);
      I.stop_req = true;
    }
    I.in_cv.notify_all();
    I.perception_thread.join();
    throw;
  }
  I.running.store(true);
  std::lock_guard<std::mutex> lk(I.out_m);
  I.st.running = true;
}

void Pipeline::stop() {
  Impl& I = *impl_;
  std::lock_guard<std::mutex> life(I.life_m);
  if (!I.running.load()) return;
  {
    std::lock_guard<std::mutex> lk(I.in_m);
    I.stop_req = true;
  }
  I.in_cv.notify_all();
  I.stop_cv.notify_all();
  if (I.perception_thread.joinable()) I.perception_thread.join();
  if (I.control_thread.joinable()) I.control_thread.join();
  I.running.store(false);
  std::lock_guard<std::mutex> lk(I.out_m);
  I.st.running = false;
}

bool Pipeline::running() const { return impl_->running.load(); }

PipelineStep Pipeline::step(double now) {
  Impl& I = *impl_;
  if (I.opt.mode != PipelineMode::Stepped)
    throw Error(ErrorCode::Unsupported, "step() needs PipelineMode::Stepped; threaded mode runs its own threads");
  if (!std::isfinite(now)) throw Error(ErrorCode::InvalidInput, "non-finite time", "Pipeline::step");
  std::lock_guard<std::mutex> ctrl(I.ctrl_m);
  PipelineStep out;
  for (;;) {
    SensorInput in;
    {
      std::lock_guard<std::mutex> lk(I.in_m);
      if (I.queue.empty()) break;
      in = std::move(I.queue.front());
      I.queue.pop_front();
    }
    I.process_guarded(in);
    ++out.inputs_processed;
  }
  out.updated = I.update(now, &out.replan);
  return out;
}

void Pipeline::inspect_map(const std::function<void(const map::LocalMap&)>& f) const {
  std::shared_lock<std::shared_mutex> lk(impl_->map_m);
  f(impl_->local_map);
}

}  // namespace henav
