// henav::map benchmarks: depth fusion of one 640x480 frame, window shifts, inflated queries.
// The scene is synthetic and fixed (seeded where random), caches are warm: the same frame is
// fused every iteration into a map that has already seen it.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "henav/core/camera.hpp"
#include "henav/map/local_map.hpp"

namespace {

using henav::CameraIntrinsics;
using henav::DepthImage;
using henav::Pose;
using henav::map::LocalMap;
using henav::map::Predictions;

struct Box {
  Eigen::Vector3d lo, hi;
};

// Ray-box slab test; returns the entry distance or +inf.
double hit_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Box& b) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < b.lo[a] || o[a] > b.hi[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double ta = (b.lo[a] - o[a]) / d[a], tb = (b.hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1 ? t0 : std::numeric_limits<double>::infinity();
}

// Robot at (0, 0, 1) looking along +x: floor, a back wall at 6 m (beyond the 5 m depth filter),
// a side wall at y = -2.5, boxes and a pillar at 1.5-4.8 m, open sky (no return) above 3 m.
Pose scene_pose() { return Pose::from_xyz_yaw(Eigen::Vector3d(0.0, 0.0, 1.0), 0.0) * henav::camera_to_body(); }

DepthImage scene_depth(const CameraIntrinsics& k) {
  const std::vector<Box> boxes = {
      {{6.0, -10.0, 0.0}, {6.5, 10.0, 3.0}},    // back wall
      {{-1.0, -2.8, 0.0}, {8.0, -2.5, 3.0}},    // side wall
      {{1.5, 0.3, 0.0}, {2.0, 0.9, 1.2}},       // boxes
      {{3.0, -1.2, 0.0}, {3.6, -0.4, 2.0}},
      {{4.2, 1.0, 0.0}, {4.8, 1.8, 0.8}},
      {{2.5, 1.5, 0.0}, {2.8, 1.8, 3.0}},       // pillar
      {{-10.0, -10.0, -1.0}, {10.0, 10.0, 0.0}}  // floor
  };
  const Pose pose = scene_pose();
  DepthImage img(k.width, k.height);
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3d dir = pose.rotation * k.ray(u + 0.5, v + 0.5);  // optical z = 1: t is depth
      double t = std::numeric_limits<double>::infinity();
      for (const Box& b : boxes) t = std::min(t, hit_box(pose.translation, dir, b));
      img.at(u, v) = t < 10.0 ? static_cast<float>(t) : 0.0f;
    }
  return img;
}

void BM_DepthFusionFrame(benchmark::State& state) {
  const CameraIntrinsics k;
  const DepthImage img = scene_depth(k);
  const Pose pose = scene_pose();
  henav::map::LocalMapOptions o;
  o.pixel_skip = static_cast<int>(state.range(0));
  o.stop_at_cleared = state.range(1) != 0;
  LocalMap map(o, pose.translation);
  for (int i = 0; i < 5; ++i) map.insert_depth_image(img, k, pose);  // warm-up: buffers sized
  double proj = 0.0, ray = 0.0;
  std::size_t rays = 0, cells = 0;
  for (auto _ : state) {
    const henav::map::FusionStats st = map.insert_depth_image(img, k, pose);
    proj += st.projection_ms;
    ray += st.raycast_ms;
    rays += st.points_used;
    cells += st.cells_updated;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["projection_ms"] = proj / n;
  state.counters["raycast_ms"] = ray / n;
  state.counters["rays"] = static_cast<double>(rays) / n;
  state.counters["cells_updated"] = static_cast<double>(cells) / n;
  state.SetItemsProcessed(static_cast<int64_t>(rays));
  state.SetLabel("640x480, 4.5 m rays, skip " + std::to_string(o.pixel_skip) +
                 (o.stop_at_cleared ? ", EGO early stop" : ", full rays"));
}
// Args: pixel skip, stop_at_cleared.
BENCHMARK(BM_DepthFusionFrame)->Args({2, 0})->Args({1, 0})->Args({2, 1})->Unit(benchmark::kMillisecond);

// Shift the window back and forth by `cells` along x (each iteration is one shift).
void BM_WindowShift(benchmark::State& state) {
  const CameraIntrinsics k;
  const Pose pose = scene_pose();
  LocalMap map({}, pose.translation);
  const DepthImage img = scene_depth(k);
  for (int i = 0; i < 3; ++i) map.insert_depth_image(img, k, pose);
  const double d = 0.1 * static_cast<double>(state.range(0));
  bool out = true;
  for (auto _ : state) {
    map.move_to(pose.translation + Eigen::Vector3d(out ? d : 0.0, 0.0, 0.0));
    out = !out;
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.SetLabel("128x128x32 window, 0.1 m cells");
}
BENCHMARK(BM_WindowShift)->Arg(1)->Arg(10)->Unit(benchmark::kMicrosecond);

void BM_InflatedQuery(benchmark::State& state) {
  const CameraIntrinsics k;
  const Pose pose = scene_pose();
  LocalMap map({}, pose.translation);
  const DepthImage img = scene_depth(k);
  for (int i = 0; i < 3; ++i) map.insert_depth_image(img, k, pose);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(-1.0, 6.0), uy(-3.0, 3.0), uz(0.05, 2.4);
  std::vector<Eigen::Vector3d> pts(1 << 16);
  for (auto& p : pts) p = Eigen::Vector3d(ux(rng), uy(rng), uz(rng));
  const henav::map::OccupancyQuery& q = map;  // through the interface, as the planner calls it
  std::size_t i = 0, hits = 0;
  for (auto _ : state) {
    hits += q.is_occupied_inflated(pts[i], Predictions::Include);
    i = (i + 1) & (pts.size() - 1);
  }
  benchmark::DoNotOptimize(hits);
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.SetLabel("random points in the seen scene, seed 42");
}
BENCHMARK(BM_InflatedQuery);

void BM_RayBlocked(benchmark::State& state) {
  const CameraIntrinsics k;
  const Pose pose = scene_pose();
  LocalMap map({}, pose.translation);
  const DepthImage img = scene_depth(k);
  for (int i = 0; i < 3; ++i) map.insert_depth_image(img, k, pose);
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> ux(-1.0, 6.0), uy(-3.0, 3.0), uz(0.05, 2.4), step(-1.0, 1.0);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> segs(1 << 12);
  for (auto& s : segs) {
    s.first = Eigen::Vector3d(ux(rng), uy(rng), uz(rng));
    s.second = s.first + Eigen::Vector3d(step(rng), step(rng), 0.2 * step(rng));
  }
  std::size_t i = 0, hits = 0;
  for (auto _ : state) {
    hits += map.ray_blocked(segs[i].first, segs[i].second, true, Predictions::Include);
    i = (i + 1) & (segs.size() - 1);
  }
  benchmark::DoNotOptimize(hits);
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.SetLabel("segments up to 1.4 m, inflated, seed 43");
}
BENCHMARK(BM_RayBlocked);

}  // namespace
