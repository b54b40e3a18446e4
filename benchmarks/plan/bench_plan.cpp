// AgPlanner::plan() as the replanner's GEN_NEW_TRAJ calls it: a new trajectory from rest on the
// floor to a ground goal about 7 m ahead, on seeded `room` and `corridor` worlds (30 start/goal pairs
// each) mapped from the TRUE world (voxelised into a LocalMap window centred on the pair; no
// sensing; the map is built once and not timed). Each benchmark iteration plans one pair, in
// turn; the pairs are planned once each per run (Iterations = pair count), so "success" is the
// first-call success rate. Counters (ms, over the calls): median and p95 of the front end,
// the rebound optimisation, the refinement (time re-allocation + refinement) and the whole
// plan() call; `success` (has a path), `exact` (status Success), `fallback` (the front-end fit
// was returned). HENAV_BENCH_VERBOSE=1 prints each call's status. Run:
//   henav_plan_bench --benchmark_filter=BM_AgPlanNew7m
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "henav/map/local_map.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/plan/trajectory.hpp"
#include "henav/sim/world_gen.hpp"

namespace {

using henav::plan::AgPlanner;
using henav::plan::PlanningProblem;
using henav::plan::PlanResult;
using henav::plan::PlanStatus;

constexpr std::size_t kPairs = 30;
constexpr double kLength = 7.0;  // m

struct Pair {
  std::unique_ptr<henav::map::LocalMap> map;
  Eigen::Vector3d start, goal;
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

std::unique_ptr<henav::map::LocalMap> map_of(const henav::sim::World& w, const Eigen::Vector3d& centre) {
  henav::map::LocalMapOptions o;
  auto m = std::make_unique<henav::map::LocalMap>(o, centre);
  const henav::sim::VoxelGrid g = w.voxelize(m->resolution(), m->bounds());
  for (int kz = 0; kz < g.nz; ++kz)
    for (int ky = 0; ky < g.ny; ++ky)
      for (int kx = 0; kx < g.nx; ++kx) {
        const Eigen::Vector3d c = g.centre(kx, ky, kz);
        // Below z = 0 is the map's floor rule (marking it would inflate the floor into the
        // ground layer).
        m->set_cell(c, g.occupied(kx, ky, kz) && c.z() > 0.0 ? henav::map::CellState::Occupied
                                                            : henav::map::CellState::Free);
      }
  return m;
}

// As conservative as the front end's goal/start check: the footprint circle's square and the
// half height, both grown by body_margin (HybridAStarParams), any yaw.
bool blocked(const henav::map::OccupancyQuery& m, const henav::RobotBody& body, const Eigen::Vector3d& p) {
  const double margin = henav::plan::HybridAStarParams{}.body_margin;
  const double r = body.footprint_radius() + margin;
  henav::RobotBody b = body;
  b.shape = henav::RobotBody::Shape::Box;
  b.box_size = Eigen::Vector3d(2.0 * r + 2e-3, 2.0 * r + 2e-3, 2.0 * (body.half_height() + margin) + 2e-3);
  return henav::plan::body_collides(m, b, p, 0.0);
}

// Pairs: seed s of the kind; start at the world's start (on the floor), goal kLength ahead
// towards the world's goal (room: rotated by a seeded angle in [-0.5, 0.5] rad), moved by up to
// 1 m along the line until the body fits; seeds whose start or goal does not fit are skipped.
const std::vector<Pair>& pairs(henav::sim::WorldKind kind) {
  static std::vector<Pair> cache[2];
  std::vector<Pair>& out = cache[kind == henav::sim::WorldKind::Room ? 0 : 1];
  if (!out.empty()) return out;
  const henav::RobotBody body;
  for (std::uint64_t seed = 1; out.size() < kPairs && seed < 200; ++seed) {
    const henav::sim::World w = henav::sim::generate_world(kind, seed);
    const Eigen::Vector3d a(w.start().x(), w.start().y(), 0.1);
    Eigen::Vector3d dir = w.goal() - w.start();
    dir.z() = 0.0;
    if (dir.norm() < 1e-9) continue;
    dir.normalize();
    // Room: a deterministic spread of headings; corridor: along the corridor.
    const double ang = kind == henav::sim::WorldKind::Room ? 0.5 * std::sin(static_cast<double>(seed) * 12.9898) : 0.0;
    const Eigen::Vector3d d(std::cos(ang) * dir.x() - std::sin(ang) * dir.y(),
                            std::sin(ang) * dir.x() + std::cos(ang) * dir.y(), 0.0);
    auto m = map_of(w, a + 0.5 * kLength * d);
    if (blocked(*m, body, a)) continue;
    // The goal: the nearest point to kLength along d (+-0.1, 0.2, ... 1 m) that the body fits.
    bool found = false;
    Eigen::Vector3d b;
    for (int k = 0; k <= 20 && !found; ++k) {
      b = a + (kLength + 0.1 * ((k + 1) / 2) * (k % 2 == 1 ? -1.0 : 1.0)) * d;
      found = !blocked(*m, body, b);
    }
    if (!found) continue;
    out.push_back({std::move(m), a, b});
  }
  return out;
}

void BM_AgPlanNew7m(benchmark::State& state) {
  const auto kind = state.range(0) == 0 ? henav::sim::WorldKind::Room : henav::sim::WorldKind::Corridor;
  const std::vector<Pair>& all = pairs(kind);
  if (all.empty()) {
    state.SkipWithError("no scenes");
    return;
  }
  AgPlanner planner;
  std::vector<double> fe, opt, ref, total;
  int ok = 0, exact = 0, fallback = 0, calls = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    const Pair& p = all[i++ % all.size()];
    PlanningProblem pb;
    pb.start.p = p.start;
    pb.start.yaw = 0.0;
    pb.goal.p = p.goal;
    pb.map = p.map.get();
    const PlanResult r = planner.plan(pb);
    benchmark::DoNotOptimize(r.trajectory.duration());
    fe.push_back(r.timings.front_end_ms);
    opt.push_back(r.timings.optimize_ms);
    ref.push_back(r.timings.refine_ms);
    total.push_back(r.timings.total_ms);
    ++calls;
    if (henav::plan::has_path(r.status) && !r.trajectory.empty()) ++ok;
    if (r.status == PlanStatus::Success) ++exact;
    if (r.used_fallback) ++fallback;
    if (std::getenv("HENAV_BENCH_VERBOSE"))
      std::fprintf(stderr, "%s pair %zu: %s (%s) fe %.1f ms total %.1f ms\n", kind == henav::sim::WorldKind::Room ? "room" : "corridor",
                   (i - 1) % all.size(), std::string(henav::plan::to_string(r.status)).c_str(), r.message.c_str(),
                   r.timings.front_end_ms, r.timings.total_ms);
  }
  const double n = std::max(1, calls);
  state.counters["fe_med"] = quantile(fe, 0.5);
  state.counters["fe_p95"] = quantile(fe, 0.95);
  state.counters["opt_med"] = quantile(opt, 0.5);
  state.counters["opt_p95"] = quantile(opt, 0.95);
  state.counters["ref_med"] = quantile(ref, 0.5);
  state.counters["ref_p95"] = quantile(ref, 0.95);
  state.counters["tot_med"] = quantile(total, 0.5);
  state.counters["tot_p95"] = quantile(total, 0.95);
  state.counters["success"] = ok / n;
  state.counters["exact"] = exact / n;
  state.counters["fallback"] = fallback / n;
  state.counters["pairs"] = static_cast<double>(all.size());
  state.SetLabel(kind == henav::sim::WorldKind::Room ? "room" : "corridor");
}
BENCHMARK(BM_AgPlanNew7m)->Arg(0)->Arg(1)->Iterations(kPairs)->Unit(benchmark::kMillisecond);

}  // namespace
