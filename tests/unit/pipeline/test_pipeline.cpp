// henav::Pipeline: options, stepped mode (deterministic closed loop with the real depth camera in
// a seeded room), threaded mode in (scaled) real time, stop / restart / destruction while busy,
// and a concurrency hammer (run under ThreadSanitizer by scripts/test.sh --tsan).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/pipeline.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/sim/depth_camera.hpp"
#include "henav/sim/world_gen.hpp"

namespace henav {
namespace {

using V3 = Eigen::Vector3d;


// The nearest floor spot to p (scanning y, then x) where a 1 m box fits.
V3 free_spot(const sim::World& w, const V3& p) {
  RobotBody big;
  big.box_size = V3(1.0, 1.0, 0.2);
  for (int ix = 0; ix <= 40; ++ix) {
    const double dx = 0.1 * ((ix + 1) / 2) * (ix % 2 == 1 ? 1.0 : -1.0);
    for (double dy = 0.0; dy < 3.0; dy += 0.1)
      for (double s : {1.0, -1.0}) {
        const V3 q(p.x() + dx, p.y() + s * dy, 0.1);
        if (!w.collides(big, Pose::from_xyz_yaw(q, 0.0))) return q;
      }
  }
  return p;
}

struct Scene {
  sim::World world;
  V3 start, goal;
};

// Room seed 1: from the world's start, a goal ~5.5 m ahead (before the barrier at x = 0).
Scene room_scene() {
  Scene s;
  s.world = sim::generate_world(sim::WorldKind::Room, 1);
  s.start = s.world.start();
  s.goal = free_spot(s.world, V3(s.start.x() + 5.5, s.start.y(), 0.1));
  return s;
}

// A small wall of points 2 m ahead of `origin` (for the hammer tests).
std::vector<V3> wall_cloud(const V3& origin) {
  std::vector<V3> pts;
  for (double y = -1.0; y <= 1.0; y += 0.1)
    for (double z = 0.1; z <= 1.0; z += 0.1) pts.emplace_back(origin.x() + 2.0, origin.y() + y, z);
  return pts;
}

// A LocalPlanner that runs a real AgPlanner and counts what the Pipeline asks of it.
class CountingPlanner final : public plan::LocalPlanner {
 public:
  CountingPlanner(std::atomic<int>* plans, std::atomic<int>* notes) : plans_(plans), notes_(notes) {}
  std::string_view name() const override { return "counting-ag"; }
  plan::PlanResult plan(const plan::PlanningProblem& problem, const plan::Termination& termination,
                        double start_time) override {
    ++*plans_;
    return inner_.plan(problem, termination, start_time);
  }
  void notify_map_updated() override { ++*notes_; }

 private:
  plan::AgPlanner inner_;
  std::atomic<int>* plans_;
  std::atomic<int>* notes_;
};

TEST(Pipeline, OptionsValidation) {
  PipelineOptions o;
  EXPECT_TRUE(o.validate().is_ok()) << o.validate().message();
  EXPECT_EQ(o.mode, PipelineMode::Threaded);
  EXPECT_DOUBLE_EQ(o.control_rate_hz, 100.0);

  auto bad = [](auto mutate, const char* field) {
    PipelineOptions b;
    mutate(b);
    const Status s = b.validate();
    EXPECT_FALSE(s.is_ok()) << field;
    EXPECT_NE(s.message().find(field), std::string::npos) << s.message();
    b.mode = PipelineMode::Stepped;
    try {
      Pipeline p(b);
      ADD_FAILURE() << "constructed with a bad " << field;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
    }
  };
  bad([](PipelineOptions& b) { b.control_rate_hz = 0.0; }, "control_rate_hz");
  bad([](PipelineOptions& b) { b.control_rate_hz = std::nan(""); }, "control_rate_hz");
  bad([](PipelineOptions& b) { b.network_rate_hz = -1.0; }, "network_rate_hz");
  bad([](PipelineOptions& b) { b.prediction_support_cells = -2; }, "prediction_support_cells");
  bad([](PipelineOptions& b) { b.max_queued_inputs = 0; }, "max_queued_inputs");
  bad([](PipelineOptions& b) { b.timing_history = 0; }, "timing_history");
  bad([](PipelineOptions& b) { b.map.resolution = -0.1; }, "map");
  bad([](PipelineOptions& b) { b.body.box_size.x() = 0.0; }, "body");
  bad([](PipelineOptions& b) { b.replanner.planning_horizon = -1.0; }, "replanner");
  bad([](PipelineOptions& b) { b.energy.fly_power_w = 0.0; }, "energy");

  // Weights that cannot be loaded are refused at construction, not silently ignored.
  PipelineOptions w;
  w.mode = PipelineMode::Stepped;
  w.weights_path = "/nonexistent/henav.hnw";
  EXPECT_THROW(Pipeline{w}, Error);
}

TEST(Pipeline, NetworkPredictionsGoIntoTheMap) {
  // The committed tiny robot-local weights (random, untrained): this checks the wiring (frames,
  // timing, insertion, expiry), not the quality of the predictions.
  PipelineOptions o;
  o.mode = PipelineMode::Stepped;
  o.weights_path = HENAV_PIPELINE_TEST_WEIGHTS;
  Pipeline p(o);
  PipelineStatus st = p.status();
  ASSERT_TRUE(st.network_active);
  EXPECT_NE(st.network_message.find("robot_local"), std::string::npos) << st.network_message;

  const sim::World world = sim::generate_world(sim::WorldKind::Room, 3);
  sim::DepthCamera cam;
  const Pose body = Pose::from_xyz_yaw(world.start(), 0.0);
  const sim::DepthFrame f = cam.render(world, body);
  p.add_depth_image(f.depth, cam.options().intrinsics, f.camera_to_world, 0.0);
  plan::State odom;
  odom.p = world.start();
  p.set_odometry(odom, 0.0);
  p.step(0.0);
  st = p.status();
  EXPECT_EQ(st.network_runs, 1u);
  EXPECT_EQ(st.input_errors, 0u) << st.last_error;
  EXPECT_EQ(p.timings().ssc_ms.count, 1u);
  EXPECT_GT(p.timings().ssc_ms.last, 0.0);
  std::size_t in_map = 0;
  p.inspect_map([&](const map::LocalMap& m) { in_map = m.prediction_count(); });
  EXPECT_EQ(in_map, st.predicted_cells);
  // Predictions older than prediction_max_age (1 s) go at the next input.
  p.add_point_cloud({}, world.start(), 5.0);
  p.step(5.0);
  st = p.status();
  EXPECT_EQ(st.network_runs, 2u);
  EXPECT_EQ(st.input_errors, 0u) << st.last_error;
  EXPECT_EQ(st.predicted_cells, 0u);
}

TEST(Pipeline, ModesAndBadInputs) {
  PipelineOptions o;
  o.mode = PipelineMode::Stepped;
  Pipeline p(o);
  const PipelineStatus st = p.status();
  EXPECT_FALSE(st.running);
  EXPECT_FALSE(st.network_active);
  EXPECT_EQ(st.network_message, "no network: map and planner only");
  EXPECT_EQ(st.planner_name, "ag");
  EXPECT_THROW(p.start(), Error);

  // Nothing to plan from before odometry arrives.
  EXPECT_FALSE(p.step(0.0).updated);
  EXPECT_EQ(p.status().state, plan::ReplanState::Init);

  CameraIntrinsics k;
  DepthImage small(10, 10);
  try {
    p.add_depth_image(small, k, Pose(), 0.0);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
  }
  DepthImage img(k.width, k.height);
  Pose nan_pose;
  nan_pose.translation.x() = std::nan("");
  try {
    p.add_depth_image(img, k, nan_pose, 0.0);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
  }
  EXPECT_THROW(p.add_point_cloud({V3(0, 0, std::nan(""))}, V3::Zero(), 0.0), Error);
  EXPECT_THROW(p.add_point_cloud({V3(1, 0, 0.5)}, V3::Zero(), std::nan("")), Error);
  plan::State bad;
  bad.v.y() = std::nan("");
  EXPECT_THROW(p.set_odometry(bad, 0.0), Error);
  plan::Goal g;
  g.p.z() = std::nan("");
  EXPECT_FALSE(p.set_goal(g).is_ok());
  EXPECT_EQ(p.status().inputs_received, 0u);  // refused inputs are not queued

  // Setpoint before any trajectory: the odometry at rest.
  plan::State o1;
  o1.p = V3(1, 2, 0.1);
  o1.yaw = 0.5;
  p.set_odometry(o1, 0.0);
  const plan::Setpoint sp = p.setpoint(3.0);
  EXPECT_EQ(sp.p, o1.p);
  EXPECT_EQ(sp.v.norm(), 0.0);
  EXPECT_DOUBLE_EQ(sp.yaw, 0.5);

  PipelineOptions t;  // threaded
  Pipeline q(t);
  EXPECT_TRUE(q.running());
  EXPECT_THROW(q.step(0.0), Error);
}

// Stepped mode, the real depth camera at 30 Hz, control at 100 Hz, perfect tracking.
struct SteppedRun {
  bool reached = false, collided = false;
  double t = 0.0;
  V3 final_p = V3::Zero();
  PipelineStatus status;
  PipelineTimings timings;
  std::vector<V3> path;
};

SteppedRun run_stepped(const Scene& s, const PipelineOptions& base, double t_max) {
  PipelineOptions o = base;
  o.mode = PipelineMode::Stepped;
  Pipeline p(o);
  plan::Goal g;
  g.p = s.goal;
  EXPECT_TRUE(p.set_goal(g).is_ok());
  sim::DepthCamera cam;
  sim::DepthFrame frame;
  plan::State odom;
  odom.p = s.start;
  odom.yaw = 0.0;
  SteppedRun r;
  long frames = 0;
  for (long k = 0; k * 0.01 < t_max; ++k) {
    const double t = k * 0.01;
    if (t + 1e-9 >= frames / 30.0) {
      cam.render(s.world, Pose::from_xyz_yaw(odom.p, *odom.yaw), frame);
      p.add_depth_image(frame.depth, cam.options().intrinsics, frame.camera_to_world, t);
      ++frames;
    }
    p.set_odometry(odom, t);
    p.step(t);
    const plan::Setpoint sp = p.setpoint(t + 0.01);
    odom = plan::to_state(sp);
    r.path.push_back(sp.p);
    r.t = t + 0.01;
    if (s.world.collides(o.body, Pose::from_xyz_yaw(sp.p, sp.yaw))) {
      r.collided = true;
      break;
    }
    if ((sp.p - s.goal).norm() <= 0.3) {
      r.reached = true;
      break;
    }
  }
  r.final_p = odom.p;
  r.status = p.status();
  r.timings = p.timings();
  return r;
}

TEST(Pipeline, SteppedModeReachesAGoalInASeededRoomWithTheDepthCamera) {
  const Scene s = room_scene();
  ASSERT_GT((s.goal - s.start).norm(), 4.0);
  std::atomic<int> plans{0}, notes{0};
  PipelineOptions o;
  o.planner_factory = [&] { return std::make_unique<CountingPlanner>(&plans, &notes); };
  const SteppedRun r = run_stepped(s, o, 25.0);
  EXPECT_TRUE(r.reached) << "t = " << r.t << " at " << r.final_p.transpose() << " state "
                         << plan::to_string(r.status.state) << ": " << r.status.last_plan_message;
  EXPECT_FALSE(r.collided) << r.final_p.transpose();
  EXPECT_EQ(r.status.planner_name, "counting-ag");
  EXPECT_GE(r.status.replanner.plan_calls, 1);
  EXPECT_EQ(plans.load(), r.status.replanner.plan_calls);
  EXPECT_GE(notes.load(), 1);  // map updates were announced to the planner
  EXPECT_GT(r.status.inputs_processed, 10u);
  EXPECT_EQ(r.status.inputs_processed, r.status.inputs_received);  // stepped: nothing dropped
  EXPECT_EQ(r.status.input_errors, 0u) << r.status.last_error;
  EXPECT_EQ(r.timings.map_ms.count, r.status.inputs_processed);
  EXPECT_GT(r.timings.map_ms.median, 0.0);
  EXPECT_GE(r.timings.plan_ms.count, 1u);
  EXPECT_GE(r.timings.plan_ms.p95, r.timings.plan_ms.median);
  EXPECT_EQ(r.timings.ssc_ms.count, 0u);  // no network

  // Deterministic: the same inputs give the same motion (checked over the first 2 s).
  const SteppedRun again = run_stepped(s, o, 2.0);
  ASSERT_GE(again.path.size(), 150u);
  ASSERT_LE(again.path.size(), r.path.size());
  for (std::size_t i = 0; i < again.path.size(); ++i) ASSERT_EQ(again.path[i], r.path[i]) << i;
}

// The threaded test's clock: a quarter of real time, but it never runs past the moment the
// camera's next frame is due. On a loaded machine the camera thread cannot render 30 frames per
// simulated second; then simulated time waits for it instead of the robot driving on with a
// slower camera, which lets the planner meet walls it has not seen (docs/sim.md, "Camera rate").
class CameraPacedClock {
 public:
  double operator()() {
    std::lock_guard<std::mutex> lk(m_);
    // Monotonic: held_ only grows by what is cut off, and frame_due_ only grows.
    double t = rate_ * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count() - held_;
    if (t > frame_due_) {
      held_ += t - frame_due_;
      t = frame_due_;
    }
    return t;
  }
  // The camera rendered the frame due at the current frame_due; the next is due `period` later.
  void frame_rendered(double period) {
    std::lock_guard<std::mutex> lk(m_);
    frame_due_ += period;
  }

 private:
  static constexpr double rate_ = 0.25;
  std::mutex m_;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
  double held_ = 0.0;       // simulated seconds spent waiting for the camera
  double frame_due_ = 0.0;  // when the next frame is due
};

TEST(Pipeline, ThreadedModeReachesTheGoalInScaledRealTime) {
  const Scene s = room_scene();
  auto clock = std::make_shared<CameraPacedClock>();
  PipelineOptions o;
  o.clock = [clock] { return (*clock)(); };
  Pipeline p(o);
  ASSERT_TRUE(p.running());

  std::mutex pose_m;
  plan::State odom;
  odom.p = s.start;
  odom.yaw = 0.0;
  p.set_odometry(odom, p.now());
  std::atomic<bool> done{false};
  std::thread camera_thread([&] {
    sim::DepthCamera cam;
    sim::DepthFrame frame;
    double next = 0.0;
    while (!done.load()) {
      const double t = p.now();
      if (t >= next) {
        Pose body;
        {
          std::lock_guard<std::mutex> lk(pose_m);
          body = Pose::from_xyz_yaw(odom.p, odom.yaw.value_or(0.0));
        }
        cam.render(s.world, body, frame);
        p.add_depth_image(frame.depth, cam.options().intrinsics, frame.camera_to_world, t);
        next += 1.0 / 30.0;
        clock->frame_rendered(1.0 / 30.0);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  // Wait for a few frames before giving the goal (as a robot would after start-up).
  while (p.status().inputs_processed < 3 && p.now() < 10.0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  plan::Goal g;
  g.p = s.goal;
  ASSERT_TRUE(p.set_goal(g).is_ok());

  bool reached = false, collided = false;
  V3 last = s.start;
  while (p.now() < 40.0) {
    const double t = p.now();
    const plan::Setpoint sp = p.setpoint(t);
    {
      std::lock_guard<std::mutex> lk(pose_m);
      odom = plan::to_state(sp);
    }
    p.set_odometry(plan::to_state(sp), t);
    last = sp.p;
    if (s.world.collides(o.body, Pose::from_xyz_yaw(sp.p, sp.yaw))) collided = true;
    if ((sp.p - s.goal).norm() <= 0.3) {
      reached = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  done = true;
  camera_thread.join();
  p.stop();
  const PipelineStatus st = p.status();
  EXPECT_TRUE(reached) << "at " << last.transpose() << " goal " << s.goal.transpose() << " state "
                       << plan::to_string(st.state) << ": " << st.last_plan_message << " | " << st.last_error;
  EXPECT_FALSE(collided);
  EXPECT_FALSE(st.running);
  EXPECT_GT(st.updates, 10u);
  EXPECT_GE(st.replanner.plan_calls, 1);
  EXPECT_GT(st.inputs_processed, 3u);
  EXPECT_EQ(st.input_errors, 0u) << st.last_error;
  EXPECT_LE(st.inputs_processed + st.inputs_dropped, st.inputs_received);
  EXPECT_GT(p.timings().map_ms.count, 0u);
}

TEST(Pipeline, StopRestartAndDestroyWhileBusy) {
  PipelineOptions o;
  o.max_queued_inputs = 2;
  auto p = std::make_unique<Pipeline>(o);
  plan::State odom;
  odom.p = V3(0, 0, 0.1);
  odom.yaw = 0.0;
  p->set_odometry(odom, p->now());
  plan::Goal g;
  g.p = V3(6, 0.5, 0.1);
  ASSERT_TRUE(p->set_goal(g).is_ok());
  const std::vector<V3> cloud = wall_cloud(odom.p);
  auto feed = [&](int n) {
    for (int i = 0; i < n; ++i) {
      p->add_point_cloud(cloud, odom.p, p->now());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  };
  feed(30);
  // Wait until the control thread has run and planned.
  for (int i = 0; i < 2000 && p->status().replanner.plan_calls == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GE(p->status().replanner.plan_calls, 1) << p->status().last_plan_message;

  p->stop();
  p->stop();  // idempotent
  EXPECT_FALSE(p->running());
  const PipelineStatus stopped = p->status();
  // Stopped: inputs still queue (up to the limit) but nothing runs.
  feed(5);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const PipelineStatus later = p->status();
  EXPECT_EQ(later.updates, stopped.updates);
  EXPECT_EQ(later.inputs_processed, stopped.inputs_processed);
  EXPECT_EQ(later.inputs_received, stopped.inputs_received + 5);
  const plan::Setpoint sp = p->setpoint(p->now());  // still answers
  EXPECT_TRUE(sp.p.allFinite());

  p->start();
  p->start();  // idempotent
  EXPECT_TRUE(p->running());
  for (int i = 0; i < 2000 && p->status().updates <= later.updates + 5; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_GT(p->status().updates, later.updates + 5);
  EXPECT_GT(p->status().inputs_processed, later.inputs_processed);  // the queued ones

  // Destroy while the queue is full and a replan may be running: must join, not hang.
  g.p = V3(-6, -0.5, 0.1);
  ASSERT_TRUE(p->set_goal(g).is_ok());
  feed(10);
  p.reset();

  // And a pipeline destroyed right after construction.
  { Pipeline q(o); }
}

TEST(Pipeline, ConcurrentSensorOdometryGoalAndSetpointCalls) {
  PipelineOptions o;
  o.max_queued_inputs = 3;
  o.control_rate_hz = 200.0;
  Pipeline p(o);
  std::atomic<bool> go{false}, done{false};
  std::atomic<std::uint64_t> clouds{0}, images{0}, refused{0}, setpoints{0}, odoms{0};
  const auto run_for = std::chrono::milliseconds(1500);

  std::vector<std::thread> threads;
  threads.emplace_back([&] {  // point clouds
    while (!go) std::this_thread::yield();
    const V3 origin(0, 0, 0.1);
    const std::vector<V3> cloud = wall_cloud(origin);
    while (!done) {
      p.add_point_cloud(cloud, origin, p.now());
      ++clouds;
      std::this_thread::sleep_for(std::chrono::milliseconds(3));
    }
  });
  threads.emplace_back([&] {  // depth images, and bad inputs that must throw without harm
    while (!go) std::this_thread::yield();
    CameraIntrinsics k;
    DepthImage img(k.width, k.height);
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) img.at(u, v) = 3.0f;
    const Pose cam = Pose::from_xyz_yaw(V3(0, 0, 0.5), 0.0) * camera_to_body();
    while (!done) {
      p.add_depth_image(img, k, cam, p.now());
      ++images;
      try {
        p.add_point_cloud({V3(std::nan(""), 0, 0)}, V3::Zero(), p.now());
      } catch (const Error&) {
        ++refused;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  threads.emplace_back([&] {  // odometry
    while (!go) std::this_thread::yield();
    while (!done) {
      const plan::Setpoint sp = p.setpoint(p.now());
      plan::State s = plan::to_state(sp);
      s.p.z() = 0.1;
      p.set_odometry(s, p.now());
      ++odoms;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  threads.emplace_back([&] {  // goals, status and timings
    while (!go) std::this_thread::yield();
    int i = 0;
    while (!done) {
      plan::Goal g;
      g.p = (i++ % 2 == 0) ? V3(1.0, 2.0, 0.1) : V3(-1.5, -1.0, 0.1);
      EXPECT_TRUE(p.set_goal(g).is_ok());
      const PipelineStatus st = p.status();
      EXPECT_LE(st.inputs_processed + st.inputs_dropped, st.inputs_received);
      const PipelineTimings tm = p.timings();
      EXPECT_GE(tm.map_ms.p95, 0.0);
      (void)p.timing_samples();
      std::this_thread::sleep_for(std::chrono::milliseconds(40));
    }
  });
  for (int n = 0; n < 2; ++n)
    threads.emplace_back([&] {  // the trajectory server side
      while (!go) std::this_thread::yield();
      while (!done) {
        const plan::Setpoint sp = p.setpoint(p.now() + 0.1);
        EXPECT_TRUE(sp.p.allFinite());
        ++setpoints;
        if (setpoints % 64 == 0) (void)p.trajectory();
        if (setpoints % 256 == 0)
          p.inspect_map([](const map::LocalMap& m) { EXPECT_GT(m.cell_count(), 0u); });
        std::this_thread::yield();
      }
    });
  go = true;
  std::this_thread::sleep_for(run_for);
  done = true;
  for (auto& t : threads) t.join();
  p.stop();

  const PipelineStatus st = p.status();
  EXPECT_EQ(st.inputs_received, clouds.load() + images.load());
  EXPECT_GT(refused.load(), 0u);
  EXPECT_EQ(st.odometry_received, odoms.load());
  EXPECT_GT(setpoints.load(), 100u);
  EXPECT_GT(st.inputs_processed, 0u);
  EXPECT_LE(st.inputs_processed + st.inputs_dropped, st.inputs_received);
  EXPECT_GT(st.updates, 0u);
  EXPECT_EQ(st.input_errors, 0u) << st.last_error;
  EXPECT_TRUE(st.has_goal);
}

}  // namespace
}  // namespace henav
