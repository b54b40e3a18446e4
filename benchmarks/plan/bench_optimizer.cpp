// BsplineOptimizer::optimize (rebound + refinement, guide A* and pairs included) on 7 m
// trajectories through seeded `room` worlds (planner-spec.md §5.1), mapped from the TRUE world
// (voxelised into a LocalMap window; no sensing). The initial trajectory is EGO's: a straight
// line sampled at control_point_distance and fitted with parameterize_to_bspline, at rest at
// both ends, at 1 m height (aerial) or on the ground. The map is built once per scene (not
// timed); caches are warm after the first iteration. Run with --benchmark_repetitions=5 for the
// median and p95 aggregates.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <memory>
#include <vector>

#include "../../tests/unit/plan/plan_scene.hpp"
#include "henav/map/local_map.hpp"
#include "henav/plan/optimizer.hpp"
#include "henav/sim/world_gen.hpp"

namespace {

using henav::plan::BsplineOptimizer;
using henav::plan::OptimizeProblem;
using henav::plan::OptimizeStatus;
using henav::plan::OptimizerParams;
using henav::plan::Termination;
using henav::plan::UniformBspline;

struct Scene {
  std::unique_ptr<henav::map::LocalMap> map;
  Eigen::MatrixXd q0;
  bool ground = false;
};

double p95(const std::vector<double>& v) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  if (s.empty()) return 0.0;
  const std::size_t idx = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(s.size()))) - 1;
  return s[std::min(idx, s.size() - 1)];
}

Eigen::MatrixXd line(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double ts, double spacing) {
  const int k = static_cast<int>(std::ceil((b - a).norm() / spacing)) + 1;
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < k; ++i) pts.push_back(a + (b - a) * (static_cast<double>(i) / (k - 1)));
  return UniformBspline::parameterize_to_bspline(ts, pts, {});
}

// Scenes: seeds 1.. of the room; from the world's start 7 m towards its goal, the endpoints moved
// along the line until free in the inflated map. Half the scenes aerial (z 1 m), half ground.
const std::vector<Scene>& scenes() {
  static const std::vector<Scene> all = [] {
    std::vector<Scene> out;
    const OptimizerParams params;
    const double ts = params.knot_interval_for(2.0);
    for (std::uint64_t seed = 1; out.size() < 8 && seed < 40; ++seed) {
      const henav::sim::World w = henav::sim::generate_world(henav::sim::WorldKind::Room, seed);
      const bool ground = out.size() % 2 == 1;
      const double z = ground ? 0.1 : 1.0;
      Eigen::Vector3d a(w.start().x(), w.start().y(), z);
      Eigen::Vector3d dir = w.goal() - w.start();
      dir.z() = 0.0;
      dir.normalize();
      Eigen::Vector3d b = a + 7.0 * dir;
      auto m = henav::plan::test::local_map_from_world(w, 0.5 * (a + b));  // the shared rule (plan_scene.hpp)
      if (m->is_occupied_inflated(a) || m->is_occupied_inflated(b)) continue;
      Scene s;
      s.q0 = line(a, b, ts, params.control_point_distance);
      s.map = std::move(m);
      s.ground = ground;
      out.push_back(std::move(s));
    }
    return out;
  }();
  return all;
}

void run_scene(benchmark::State& state, const Scene& sc, BsplineOptimizer& opt, int* ok, int* rebounds,
               int* iterations) {
  OptimizeProblem p;
  p.map = sc.map.get();
  p.knot_interval = OptimizerParams{}.knot_interval_for(p.limits.max_vel);
  const auto s = opt.optimize(sc.q0, p, Termination::after(1000.0));
  benchmark::DoNotOptimize(s.control_points.data());
  if (s.status == OptimizeStatus::Converged || s.status == OptimizeStatus::MaxIterations) ++*ok;
  *rebounds += s.rebounds;
  *iterations += s.iterations;
  (void)state;
}

// One scene per benchmark argument.
void BM_OptimizeRoom7m(benchmark::State& state) {
  const auto& all = scenes();
  const auto& sc = all[static_cast<std::size_t>(state.range(0)) % all.size()];
  BsplineOptimizer opt;
  int ok = 0, rebounds = 0, iterations = 0, runs = 0;
  for (auto _ : state) {
    run_scene(state, sc, opt, &ok, &rebounds, &iterations);
    ++runs;
  }
  state.counters["success"] = static_cast<double>(ok) / std::max(1, runs);
  state.counters["rebounds"] = static_cast<double>(rebounds) / std::max(1, runs);
  state.counters["evals"] = static_cast<double>(iterations) / std::max(1, runs);
  state.SetLabel(sc.ground ? "ground" : "aerial");
}
BENCHMARK(BM_OptimizeRoom7m)
    ->DenseRange(0, 7)
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("p95", p95);

// All scenes in turn: the time per iteration is the mean over the scenes.
void BM_OptimizeRoom7mAll(benchmark::State& state) {
  const auto& all = scenes();
  BsplineOptimizer opt;
  int ok = 0, rebounds = 0, iterations = 0, runs = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    run_scene(state, all[i++ % all.size()], opt, &ok, &rebounds, &iterations);
    ++runs;
  }
  state.counters["success"] = static_cast<double>(ok) / std::max(1, runs);
  state.counters["rebounds"] = static_cast<double>(rebounds) / std::max(1, runs);
  state.counters["evals"] = static_cast<double>(iterations) / std::max(1, runs);
  state.counters["scenes"] = static_cast<double>(all.size());
}
BENCHMARK(BM_OptimizeRoom7mAll)->Unit(benchmark::kMillisecond)->ComputeStatistics("p95", p95);

}  // namespace

// Prints each scene's outcome once (not a timing): --benchmark_filter=Diagnose
void BM_Diagnose(benchmark::State& state) {
  const auto& all = scenes();
  for (auto _ : state) {
    for (std::size_t i = 0; i < all.size(); ++i) {
      OptimizerParams prm;
      if (const char* e = std::getenv("RESTARTS")) prm.max_restarts = std::atoi(e);
      if (const char* e = std::getenv("LC")) prm.lambda_collision = std::atof(e);
      BsplineOptimizer opt(prm);
      OptimizeProblem p;
      p.map = all[i].map.get();
      p.knot_interval = OptimizerParams{}.knot_interval_for(p.limits.max_vel);
      const auto s = opt.optimize(all[i].q0, p, Termination::after(1000.0));
      std::fprintf(stderr, "scene %zu %s: %s (%s) rebounds %d restarts %d pairs %zu refine %d\n", i,
                   all[i].ground ? "ground" : "aerial", std::string(henav::plan::to_string(s.status)).c_str(),
                   s.message.c_str(), s.rebounds, s.restarts, s.pairs, s.refine_rounds);
      if (std::getenv("VERBOSE")) {
        const auto tr = s.trajectory();
        for (int k = 0; k <= 2000; ++k) {
          const double t = tr.duration() * k / 2000;
          if (all[i].map->is_occupied_inflated(tr.evaluate(t))) {
            const auto pt = tr.evaluate(t);
            std::fprintf(stderr, "  hit t=%.2f/%.2f at %.2f %.2f %.2f\n", t, tr.duration(), pt.x(), pt.y(), pt.z());
            const int c = static_cast<int>(t / s.knot_interval);
            for (int j = std::max(0, c - 2); j < std::min<int>(s.control_points.cols(), c + 6); ++j)
              std::fprintf(stderr, "   Q%d %.2f %.2f %.2f occ %d\n", j, s.control_points(0, j), s.control_points(1, j),
                           s.control_points(2, j), (int)all[i].map->is_occupied_inflated(s.control_points.col(j)));
            break;
          }
        }
      }
    }
  }
}
BENCHMARK(BM_Diagnose)->Iterations(1);
