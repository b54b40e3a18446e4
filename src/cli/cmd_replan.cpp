// `henav replan FILE... [--dt S] [--unknown-near-radius M] [--slice Z,...]`: searches a frozen
// plan call (plan::PlanSnapshot from `henav sim --snapshot-at`) again with AG-Planner's defaults
// and prints the problem, the front-end path, top views of the map and the planner's result
// (docs/cli.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "henav/plan/ag_planner.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/plan/replanner.hpp"
#include "henav/plan/snapshot.hpp"

namespace henav::cli {
namespace {

struct ReplanArgs {
  std::vector<std::string> files;
  double dt = 0.25;
  double unknown_near_radius = -1.0;  // < 0: the default
  std::vector<double> slices;         // heights of the top views to print
};

// Top view of the map at height z, 0.1 m per character around the start (x right, y up): '#'
// seen occupied, 'p' predicted only, '.' seen free, ' ' unknown, 'S' start, 'T' target, and the
// front-end path's samples within 0.3 m of z as 'o' (in the air) or '+' (driving).
void print_slice(const plan::PlanSnapshot& snap, const plan::SearchResult& path, double z) {
  const plan::PlanningProblem pb = snap.problem();
  const double res = snap.resolution();
  const Aabb b = snap.bounds();
  const double x0 = std::max(b.min.x(), pb.start.p.x() - 6.0), x1 = std::min(b.max.x(), pb.start.p.x() + 8.0);
  const double y0 = std::max(b.min.y(), pb.start.p.y() - 4.0), y1 = std::min(b.max.y(), pb.start.p.y() + 4.0);
  const int nx = static_cast<int>(std::floor((x1 - x0) / res)), ny = static_cast<int>(std::floor((y1 - y0) / res));
  if (nx <= 0 || ny <= 0) return;
  std::vector<std::string> rows(static_cast<std::size_t>(ny), std::string(static_cast<std::size_t>(nx), ' '));
  const auto cell = [&](const Eigen::Vector3d& p, char c) {
    const int ix = static_cast<int>(std::floor((p.x() - x0) / res)), iy = static_cast<int>(std::floor((p.y() - y0) / res));
    if (ix >= 0 && iy >= 0 && ix < nx && iy < ny) rows[static_cast<std::size_t>(ny - 1 - iy)][static_cast<std::size_t>(ix)] = c;
  };
  for (int iy = 0; iy < ny; ++iy)
    for (int ix = 0; ix < nx; ++ix) {
      const Eigen::Vector3d p(x0 + (ix + 0.5) * res, y0 + (iy + 0.5) * res, z);
      const map::CellState with = snap.state(p, map::Predictions::Include);
      const map::CellState seen = snap.state(p, map::Predictions::Exclude);
      char c = ' ';
      if (seen == map::CellState::Occupied) c = '#';
      else if (with == map::CellState::Occupied) c = 'p';
      else if (seen == map::CellState::Free) c = '.';
      cell(p, c);
    }
  if (plan::has_path(path.status))
    for (const plan::PathSample& s : path.sample(0.05))
      if (std::abs(s.p.z() - z) <= 0.3) cell(s.p, s.mode == plan::Mode::Aerial ? 'o' : '+');
  cell(pb.goal.p, 'T');
  cell(pb.start.p, 'S');
  std::printf("top view at z = %.2f m: x %.1f .. %.1f (left to right), y %.1f .. %.1f (bottom to top)\n", z, x0, x1,
              y0, y1);
  for (const std::string& r : rows) std::printf("|%s|\n", r.c_str());
}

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
  for (const double z : args.slices) print_slice(snap, path, z);
  plan::AgPlanner planner(params);
  const plan::PlanResult r = planner.plan(pb, plan::Termination::never(), snap.time());
  std::printf("planner: %s: %s (%.1f ms)\n", std::string(plan::to_string(r.status)).c_str(), r.message.c_str(),
              r.timings.total_ms);
  if (!r.trajectory.empty()) {
    const plan::PlanAttempt a = plan::describe_plan(0, pb.start, pb.goal, r, snap.time());
    std::printf("  %.2f s (%.2f s flown), end (%.2f, %.2f, %.2f), x %.2f .. %.2f, y %.2f .. %.2f, z %.2f .. %.2f\n",
                a.duration, a.fly_time, a.end.x(), a.end.y(), a.end.z(), a.extent.min.x(), a.extent.max.x(),
                a.extent.min.y(), a.extent.max.y(), a.extent.min.z(), a.extent.max.z());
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
  cmd->add_option("--slice", args->slices,
                  "Print a top view of the map at these heights (m, comma-separated) with the front-end path")
      ->delimiter(',')
      ->check(CLI::Range(-1.0, 10.0));
  cmd->callback([args] {
    for (const std::string& f : args->files) replan_one(f, *args);
  });
}

}  // namespace henav::cli
