// Hybrid A* front end: search time and expansions on seeded scenes, 7 m queries, ground-truth
// grid (0.1 m, 1-cell inflation). Maps are built once outside the timed loop; the planner is
// constructed once (its pool is reused, as in the replanner). Run with
//   henav_plan_bench --benchmark_filter=HybridAStar --benchmark_repetitions=5
// and read the median / p95 aggregates. Timings on a shared machine are noisy.
// HENAV_BENCH_GROUND_FIELD (0/1, ground_distance_heuristic) and HENAV_BENCH_SEEN_BELOW (0/1,
// unknown_near_below_in_flight) override the front end's defaults.
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include <cstdlib>

#include "../../tests/unit/plan/plan_test_util.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/sim/world_gen.hpp"

namespace {

using henav::plan::HybridAStar;
using henav::plan::PlanningProblem;
using henav::plan::SearchResult;
using V3 = Eigen::Vector3d;
namespace sim = henav::sim;

struct Query {
  sim::World world;
  std::unique_ptr<henav::plan::test::GridMap> grid;
  V3 start, goal;
};

// The first floor spot near `p` (scanning y) where a 1 m box fits (the planner's body check is
// conservative: footprint radius + margin + inflation + cell rounding).
V3 free_spot(const sim::World& w, V3 p) {
  henav::RobotBody big;
  big.box_size = V3(1.0, 1.0, 0.2);
  for (double dy = 0.0; dy < 3.0; dy += 0.1)
    for (double s : {1.0, -1.0}) {
      const V3 q(p.x(), p.y() + s * dy, 0.1);
      if (!w.collides(big, henav::Pose::from_xyz_yaw(q, 0.0))) return q;
    }
  return p;
}

// Room: 7 m along x across the barrier (x = 0), centred on the room; corridor: 7 m from the start.
Query make_query(sim::WorldKind kind, std::uint64_t seed) {
  Query q;
  q.world = sim::generate_world(kind, seed);
  if (kind == sim::WorldKind::Room) {
    q.start = free_spot(q.world, V3(-3.5, q.world.goal().y() * 0.5, 0.1));
    q.goal = free_spot(q.world, V3(3.5, q.start.y(), 0.1));
  } else {
    q.start = V3(q.world.start().x(), q.world.start().y(), 0.1);
    q.goal = free_spot(q.world, V3(q.start.x() + 7.0, 0.0, 0.1));
  }
  const henav::Aabb region{V3(std::min(q.start.x(), q.goal.x()) - 2.0, -10.0, 0.0),
                           V3(std::max(q.start.x(), q.goal.x()) + 2.0, 10.0, 2.6)};
  q.grid = henav::plan::test::grid_from_world(q.world, region);
  return q;
}

void run(benchmark::State& state, sim::WorldKind kind) {
  const auto seed = static_cast<std::uint64_t>(state.range(0));
  const Query q = make_query(kind, seed);
  PlanningProblem p;
  p.start.p = q.start;
  p.start.yaw = 0.0;
  p.goal.p = q.goal;
  p.map = q.grid.get();
  // Front-end switches for A/B runs of the search alone (the names bench_plan.cpp reads too).
  henav::plan::HybridAStarParams params;
  if (const char* e = std::getenv("HENAV_BENCH_GROUND_FIELD")) params.ground_distance_heuristic = std::atoi(e) != 0;
  if (const char* e = std::getenv("HENAV_BENCH_SEEN_BELOW")) params.unknown_near_below_in_flight = std::atoi(e) != 0;
  HybridAStar planner(params);
  SearchResult r;
  for (auto _ : state) {
    r = planner.search(p);
    benchmark::DoNotOptimize(r.status);
  }
  state.counters["expansions"] = static_cast<double>(r.stats.expansions);
  state.counters["nodes"] = static_cast<double>(r.stats.nodes_allocated);
  state.counters["success"] = henav::plan::has_path(r.status) ? 1.0 : 0.0;
  state.counters["fly_s"] = r.stats.energy.fly_time_s;
  state.counters["energy_kJ"] = r.stats.energy_j / 1000.0;
  state.counters["expansions_per_s"] =
      benchmark::Counter(static_cast<double>(r.stats.expansions), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(std::string(sim::to_string(kind)) + " " + std::string(henav::plan::to_string(r.status)));
}

double p95(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  const std::size_t i = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(s.size()))) - 1;
  return s[std::min(i, s.size() - 1)];
}

void BM_HybridAStar_Room(benchmark::State& state) { run(state, sim::WorldKind::Room); }
void BM_HybridAStar_Corridor(benchmark::State& state) { run(state, sim::WorldKind::Corridor); }

BENCHMARK(BM_HybridAStar_Room)->DenseRange(1, 3)->Unit(benchmark::kMillisecond)->ComputeStatistics("p95", p95);
BENCHMARK(BM_HybridAStar_Corridor)->DenseRange(1, 3)->Unit(benchmark::kMillisecond)->ComputeStatistics("p95", p95);

}  // namespace
