// henav::sim benchmarks: world generation (with the path proof), one depth frame, voxelisation.
// Caches are warm: every iteration reuses the same world and output buffers.
#include <benchmark/benchmark.h>

#include "henav/sim/depth_camera.hpp"
#include "henav/sim/world_gen.hpp"

using namespace henav::sim;

namespace {

void BM_GenerateWorld(benchmark::State& state) {
  const auto kind = static_cast<WorldKind>(state.range(0));
  std::uint64_t seed = 0;
  int reseeds = 0;
  for (auto _ : state) {
    const World w = generate_world(kind, seed++);
    reseeds += w.reseeds();
    benchmark::DoNotOptimize(w.hash());
  }
  state.counters["reseeds_per_world"] = benchmark::Counter(reseeds, benchmark::Counter::kAvgIterations);
  state.SetLabel(std::string(to_string(kind)) + ", path proof at 0.1 m, seeds 0..n");
}
BENCHMARK(BM_GenerateWorld)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_RenderDepth(benchmark::State& state) {
  const auto kind = static_cast<WorldKind>(state.range(0));
  const World w = generate_world(kind, 1);
  DepthCamera cam;  // 640 x 480, 0.2 - 5 m, no noise
  DepthFrame frame;
  cam.render(w, w.start_pose(), frame);
  for (auto _ : state) {
    cam.render(w, w.start_pose(), frame);
    benchmark::DoNotOptimize(frame.depth.depth.data());
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480);  // rays
  state.SetLabel(std::string(to_string(kind)) + " seed 1, start pose, 640x480");
}
BENCHMARK(BM_RenderDepth)->Arg(0)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_VoxelizeRoom(benchmark::State& state) {
  const World w = generate_world(WorldKind::Room, 1);
  henav::Aabb region = w.bounds();
  region.min.z() = -0.1;
  std::size_t voxels = 0;
  for (auto _ : state) {
    const VoxelGrid g = w.voxelize(0.1, region, VoxelRule::Overlap);
    voxels = g.cls.size();
    benchmark::DoNotOptimize(g.cls.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * voxels));
  state.SetLabel("room seed 1, 20 x 20 x 5.1 m at 0.1 m, overlap rule");
}
BENCHMARK(BM_VoxelizeRoom)->Unit(benchmark::kMillisecond);

void BM_TruthPoints(benchmark::State& state) {
  const World w = generate_world(WorldKind::Room, 1);
  for (auto _ : state) {
    const TruthScan s = truth_points(w, w.start_pose());
    benchmark::DoNotOptimize(s.points.data());
  }
  state.SetLabel("room seed 1, +-5.5 x 5.5 x 4.5 m at 0.1 m");
}
BENCHMARK(BM_TruthPoints)->Unit(benchmark::kMillisecond);

}  // namespace
