// AgPlanner::plan() as the replanner calls it, on seeded `room` and `corridor` worlds (30
// start/goal pairs each) mapped from the TRUE world with the shared rule of
// tests/unit/plan/plan_scene.hpp (LocalMap window centred on the pair; no sensing; the map is
// built once and not timed).
//  * BM_AgPlanNew7m (GEN_NEW_TRAJ): a new trajectory from rest on the floor to a ground goal about
//    7 m ahead. Each iteration plans one pair, in turn, once per run (Iterations = pair count), so
//    "success" is the first-call success rate.
//  * BM_AgPlanInFlight (REPLAN_TRAJ): for each pair, the new trajectory is planned (not timed),
//    executed for `replan_after` s (1 s, EGO replans every 1.5 m), and replanned from the state on
//    it (p, v, a, mode, heading) to the same goal; only the replan is timed.
// Counters (ms, over the calls): median and p95 of the front end, the rebound optimisation, the
// refinement and the whole plan() call; `success` (has a path), `exact` (status Success),
// `fallback` (the front-end fit was returned), `contact` (fraction of calls whose trajectory
// touches the TRUE world anywhere over its whole duration: robot body, World::collides every
// 0.01 s), `clean` (success and no contact). HENAV_BENCH_VERBOSE=1 prints each call. Run:
//   henav_plan_bench --benchmark_filter=BM_AgPlan
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "../../tests/unit/plan/plan_scene.hpp"
#include "henav/map/local_map.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/plan/detail/body_clearance.hpp"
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
  henav::sim::World world;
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
  return henav::plan::test::local_map_from_world(w, centre);
}

// True when the robot body touches the true world anywhere on the trajectory (every 0.01 s and
// at the end), as the trial harness judges contact.
bool touches(const henav::plan::Trajectory& tr, const henav::sim::World& w, const henav::RobotBody& body) {
  if (tr.empty()) return false;
  for (double t = tr.start_time();; t = std::min(t + 0.01, tr.end_time())) {
    const henav::plan::Setpoint s = tr.sample(t);
    if (w.collides(body, henav::Pose::from_xyz_yaw(s.p, s.yaw))) return true;
    if (t >= tr.end_time()) break;
  }
  return false;
}

// As conservative as the front end's goal/start check: the footprint circle's square and the
// half height, both grown by body_margin (HybridAStarParams), any yaw.
bool blocked(const henav::map::OccupancyQuery& m, const henav::RobotBody& body, const Eigen::Vector3d& p) {
  const double margin = henav::plan::HybridAStarParams{}.body_margin;
  const double r = henav::plan::detail::body_reach(body, margin).x();  // the front end's reach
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
    out.push_back({w, std::move(m), a, b});
  }
  return out;
}

struct Stats {
  std::vector<double> fe, opt, ref, total;
  int ok = 0, exact = 0, fallback = 0, contact = 0, clean = 0, calls = 0;

  void add(const PlanResult& r, const Pair& p, const PlanningProblem& pb, const char* scene, std::size_t idx) {
    fe.push_back(r.timings.front_end_ms);
    opt.push_back(r.timings.optimize_ms);
    ref.push_back(r.timings.refine_ms);
    total.push_back(r.timings.total_ms);
    ++calls;
    const bool has = henav::plan::has_path(r.status) && !r.trajectory.empty();
    const bool touch = has && touches(r.trajectory, p.world, pb.body);
    if (has) ++ok;
    if (touch) ++contact;
    if (has && !touch) ++clean;
    if (r.status == PlanStatus::Success) ++exact;
    if (r.used_fallback) ++fallback;
    if (std::getenv("HENAV_BENCH_VERBOSE"))
      std::fprintf(stderr,
                   "%s pair %zu: %s%s (%s) fe %.2f ms (%zu exp, ground field %.2f ms) opt %.2f ms (%zu guide exp) "
                   "total %.2f ms\n",
                   scene, idx, std::string(henav::plan::to_string(r.status)).c_str(), touch ? " CONTACT" : "",
                   r.message.c_str(), r.timings.front_end_ms, r.search.expansions, r.search.ground_field_ms,
                   r.timings.optimize_ms, r.optimize.guide_expansions, r.timings.total_ms);
  }
  void report(benchmark::State& state, std::size_t pairs) const {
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
    state.counters["contact"] = contact / n;
    state.counters["clean"] = clean / n;
    state.counters["pairs"] = static_cast<double>(pairs);
  }
};

// Parameter overrides for experiments (benchmark only; the library reads no environment):
// HENAV_BENCH_DIST0 (optimizer.dist0), HENAV_BENCH_RESTARTS (optimizer.max_restarts),
// HENAV_BENCH_BODY_AWARE (0/1, body_aware_optimizer), HENAV_BENCH_OPTIMIZE (0/1),
// HENAV_BENCH_NEAR_END (front_end.near_end_distance), HENAV_BENCH_LAZY (0/1, front_end.lazy_collision_check),
// HENAV_BENCH_TAKEOFF (front_end.takeoff_accel_samples), HENAV_BENCH_ESCALATION
// (front_end.escalation_expansions; 0 = fixed lambda_heu), HENAV_BENCH_GUIDE_BUDGET
// (optimizer.max_guide_expansions; 0 = none), HENAV_BENCH_GROUND_FIELD (0/1,
// front_end.ground_distance_heuristic), HENAV_BENCH_GROUND_FIELD_AFTER
// (front_end.ground_field_expansions), HENAV_BENCH_SEEN_BELOW (0/1,
// front_end.unknown_near_below_in_flight), HENAV_BENCH_CURVE_AT_START (0/1: 1 = the start's velocity
// points judged on the curve, optimizer.velocity_check = CurveAtStart).
henav::plan::AgPlannerParams bench_params() {
  henav::plan::AgPlannerParams p;
  if (const char* e = std::getenv("HENAV_BENCH_DIST0")) p.optimizer.dist0 = std::atof(e);
  if (const char* e = std::getenv("HENAV_BENCH_RESTARTS")) p.optimizer.max_restarts = std::atoi(e);
  if (const char* e = std::getenv("HENAV_BENCH_BODY_AWARE")) p.body_aware_optimizer = std::atoi(e) != 0;
  if (const char* e = std::getenv("HENAV_BENCH_OPTIMIZE")) p.optimize = std::atoi(e) != 0;
  if (const char* e = std::getenv("HENAV_BENCH_NEAR_END")) p.front_end.near_end_distance = std::atof(e);
  if (const char* e = std::getenv("HENAV_BENCH_LAZY")) p.front_end.lazy_collision_check = std::atoi(e) != 0;
  if (const char* e = std::getenv("HENAV_BENCH_GROUND_FIELD")) p.front_end.ground_distance_heuristic = std::atoi(e) != 0;
  if (const char* e = std::getenv("HENAV_BENCH_GROUND_FIELD_AFTER"))
    p.front_end.ground_field_expansions = static_cast<std::size_t>(std::atoi(e));
  if (const char* e = std::getenv("HENAV_BENCH_SEEN_BELOW"))
    p.front_end.unknown_near_below_in_flight = std::atoi(e) != 0;
  if (const char* e = std::getenv("HENAV_BENCH_CURVE_AT_START"); e && std::atoi(e) != 0)
    p.optimizer.velocity_check = henav::plan::VelocityCheck::CurveAtStart;
  if (const char* e = std::getenv("HENAV_BENCH_TAKEOFF")) p.front_end.takeoff_accel_samples = std::atoi(e);
  if (const char* e = std::getenv("HENAV_BENCH_ESCALATION"))
    p.front_end.escalation_expansions = static_cast<std::size_t>(std::atol(e));
  if (const char* e = std::getenv("HENAV_BENCH_GUIDE_BUDGET"))
    p.optimizer.max_guide_expansions = static_cast<std::size_t>(std::atol(e));
  return p;
}

PlanningProblem new_problem(const Pair& p) {
  PlanningProblem pb;
  pb.start.p = p.start;
  pb.start.yaw = 0.0;
  pb.goal.p = p.goal;
  pb.map = p.map.get();
  return pb;
}

void BM_AgPlanNew7m(benchmark::State& state) {
  const auto kind = state.range(0) == 0 ? henav::sim::WorldKind::Room : henav::sim::WorldKind::Corridor;
  const char* scene = kind == henav::sim::WorldKind::Room ? "room" : "corridor";
  const std::vector<Pair>& all = pairs(kind);
  if (all.empty()) {
    state.SkipWithError("no scenes");
    return;
  }
  AgPlanner planner(bench_params());
  Stats st;
  std::size_t i = 0;
  for (auto _ : state) {
    const Pair& p = all[i++ % all.size()];
    const PlanningProblem pb = new_problem(p);
    const PlanResult r = planner.plan(pb);
    benchmark::DoNotOptimize(r.trajectory.duration());
    state.PauseTiming();
    st.add(r, p, pb, scene, (i - 1) % all.size());
    state.ResumeTiming();
  }
  st.report(state, all.size());
  state.SetLabel(scene);
}
BENCHMARK(BM_AgPlanNew7m)->Arg(0)->Arg(1)->Iterations(kPairs)->Unit(benchmark::kMillisecond);

// In-flight replan: the state `replan_after` s along the pair's new trajectory, same goal.
void BM_AgPlanInFlight(benchmark::State& state) {
  const auto kind = state.range(0) == 0 ? henav::sim::WorldKind::Room : henav::sim::WorldKind::Corridor;
  const char* scene = kind == henav::sim::WorldKind::Room ? "room-inflight" : "corridor-inflight";
  constexpr double replan_after = 1.0;  // s
  const std::vector<Pair>& all = pairs(kind);
  if (all.empty()) {
    state.SkipWithError("no scenes");
    return;
  }
  AgPlanner planner(bench_params());
  Stats st;
  int skipped = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const Pair& p = all[i++ % all.size()];
    const PlanResult first = planner.plan(new_problem(p));
    PlanningProblem pb = new_problem(p);
    const bool usable = henav::plan::has_path(first.status) && !first.trajectory.empty() &&
                        first.trajectory.duration() > replan_after + 0.5;
    if (usable) {
      const henav::plan::Setpoint s = first.trajectory.sample(first.trajectory.start_time() + replan_after);
      pb.start.p = s.p;
      pb.start.v = s.v;
      pb.start.a = s.a;
      pb.start.mode = s.mode;
      pb.start.yaw = s.yaw;
    } else {
      ++skipped;
    }
    state.ResumeTiming();
    if (!usable) continue;
    const PlanResult r = planner.plan(pb, henav::plan::Termination::never(), replan_after);
    benchmark::DoNotOptimize(r.trajectory.duration());
    state.PauseTiming();
    st.add(r, p, pb, scene, (i - 1) % all.size());
    state.ResumeTiming();
  }
  st.report(state, all.size());
  state.counters["skipped"] = skipped;
  state.SetLabel(scene);
}
BENCHMARK(BM_AgPlanInFlight)->Arg(0)->Arg(1)->Iterations(kPairs)->Unit(benchmark::kMillisecond);

}  // namespace
