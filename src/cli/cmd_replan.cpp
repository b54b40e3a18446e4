// `henav replan FILE... [--dt S] [--unknown-near-radius M]`: searches a frozen plan call
// (plan::PlanSnapshot from `henav sim --snapshot-at`) again with AG-Planner's defaults and prints
// the problem, the front-end path and the planner's result (docs/cli.md).
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/plan/snapshot.hpp"

namespace henav::cli {
namespace {

struct ReplanArgs {
  std::vector<std::string> files;
  double dt = 0.25;
  double unknown_near_radius = -1.0;  // < 0: the default
};

const char* mode_name(plan::Mode m) { return m == plan::Mode::Aerial ? "aerial" : "ground"; }

void replan_one(const std::string& file, const ReplanArgs& args) {
  const plan::PlanSnapshot snap = plan::PlanSnapshot::load(file);
  const plan::PlanningProblem pb = snap.problem();
  const Eigen::Vector3i n = snap.dims();
  std::printf("%s: t = %.3f s, map %d x %d x %d cells of %.2f m (%zu predicted)\n", file.c_str(), snap.time(), n.x(),
              n.y(), n.z(), snap.resolution(), snap.predicted_cells());
  std::printf("  start  p (%.2f, %.2f, %.2f)  v (%.2f, %.2f, %.2f)  %s\n", pb.start.p.x(), pb.start.p.y(),
              pb.start.p.z(), pb.start.v.x(), pb.start.v.y(), pb.start.v.z(), mode_name(pb.start.mode));
  std::printf("  target p (%.2f, %.2f, %.2f)  tolerance %.2f m%s\n", pb.goal.p.x(), pb.goal.p.y(), pb.goal.p.z(),
              pb.goal.tolerance, pb.goal.mode ? (std::string("  ") + mode_name(*pb.goal.mode)).c_str() : "");
  plan::AgPlannerParams params;
  if (args.unknown_near_radius >= 0.0) params.front_end.unknown_near_radius = args.unknown_near_radius;
  plan::HybridAStar front(params.front_end);
  const plan::SearchResult path = front.search(pb);
  std::printf("front end: %s (%s), %zu expansions, %.1f ms, cost %.1f, %.2f s%s\n",
              std::string(plan::to_string(path.status)).c_str(), path.message.c_str(), path.stats.expansions,
              path.stats.time_ms, path.stats.best_cost, path.duration(),
              path.stats.unknown_near_fallback ? ", unknown-free fallback" : "");
  if (plan::has_path(path.status))
    for (const plan::PathSample& s : path.sample(args.dt))
      std::printf("  t %5.2f  p %7.2f %7.2f %5.2f  v %5.2f %5.2f %5.2f  %s\n", s.t, s.p.x(), s.p.y(), s.p.z(), s.v.x(),
                  s.v.y(), s.v.z(), mode_name(s.mode));
  plan::AgPlanner planner(params);
  const plan::PlanResult r = planner.plan(pb, plan::Termination::never(), snap.time());
  std::printf("planner: %s: %s (%.1f ms)\n", std::string(plan::to_string(r.status)).c_str(), r.message.c_str(),
              r.timings.total_ms);
  if (!r.trajectory.empty()) {
    Aabb ext{pb.start.p, pb.start.p};
    double fly = 0.0;
    const double t0 = r.trajectory.start_time(), t1 = r.trajectory.end_time();
    for (double t = t0; t <= t1; t += 0.05) {
      const plan::Setpoint sp = r.trajectory.sample(t);
      ext.min = ext.min.cwiseMin(sp.p);
      ext.max = ext.max.cwiseMax(sp.p);
      if (sp.mode == plan::Mode::Aerial) fly += std::min(0.05, t1 - t);
    }
    const Eigen::Vector3d end = r.trajectory.sample(t1).p;
    std::printf("  %.2f s (%.2f s flown), end (%.2f, %.2f, %.2f), x %.2f .. %.2f, y %.2f .. %.2f, z %.2f .. %.2f\n",
                t1 - t0, fly, end.x(), end.y(), end.z(), ext.min.x(), ext.max.x(), ext.min.y(), ext.max.y(),
                ext.min.z(), ext.max.z());
  }
}

}  // namespace

void add_replan_command(CLI::App& app) {
  auto args = std::make_shared<ReplanArgs>();
  auto* cmd = app.add_subcommand(
      "replan", "Search a frozen plan call (henav sim --snapshot-at) again and print the path and the plan");
  cmd->add_option("files", args->files, "Plan snapshots (.plansnap)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--dt", args->dt, "Seconds between printed path samples")
      ->check(CLI::Range(0.01, 10.0))
      ->capture_default_str();
  cmd->add_option("--unknown-near-radius", args->unknown_near_radius,
                  "Front end's seen-space radius near the start in m (default: the planner's, 1.5)")
      ->check(CLI::Range(0.0, 20.0));
  cmd->callback([args] {
    for (const std::string& f : args->files) replan_one(f, *args);
  });
}

}  // namespace henav::cli
