// `henav demo`: the README's main job until the planner lands. Generates a seeded world, lets
// the depth camera look around from the start pose, fuses the frames into the local map, and
// writes pictures (world SVG with the mapped cells, depth and label PNGs) plus the map as an
// OctoMap .bt and a PLY.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "cli_common.hpp"
#include "henav/core/error.hpp"
#include "henav/map/local_map.hpp"
#include "henav/map/map_io.hpp"
#include "henav/sim/depth_camera.hpp"
#include "henav/sim/png.hpp"
#include "henav/sim/svg.hpp"
#include "henav/sim/world_gen.hpp"

namespace henav::cli {
namespace {

struct DemoArgs {
  WorldChoice world;
  std::string out = "out";
  int views = 24;  // 15 degrees apart, so each cell is seen in several frames (log-odds need ~3 hits)
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

void run_demo(const DemoArgs& args) {
  const sim::World world = sim::generate_world(args.world.kind(), args.world.seed);
  const std::string name = std::string(to_string(world.kind()));
  std::printf("world %s seed %llu (used seed %llu, %d reseeds): %zu obstacles, hash %016llx\n", name.c_str(),
              static_cast<unsigned long long>(world.seed()), static_cast<unsigned long long>(world.used_seed()),
              world.reseeds(), world.obstacles().size(), static_cast<unsigned long long>(world.hash()));

  sim::DepthCameraOptions cam_options;
  cam_options.labels = true;
  sim::DepthCamera camera(cam_options);
  map::LocalMap local_map({}, world.start());

  // Look around on the spot, first frame towards the goal.
  const Eigen::Vector3d to_goal = world.goal() - world.start();
  const double yaw0 = std::atan2(to_goal.y(), to_goal.x());
  std::vector<double> render_ms, fusion_ms;
  sim::DepthFrame first;
  std::size_t rays = 0;
  for (int i = 0; i < args.views; ++i) {
    const double yaw = yaw0 + 2.0 * M_PI * i / args.views;
    const Pose body = Pose::from_xyz_yaw(world.start(), yaw);
    const auto t0 = std::chrono::steady_clock::now();
    sim::DepthFrame frame = camera.render(world, body);
    render_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    const map::FusionStats stats =
        local_map.insert_depth_image(frame.depth, cam_options.intrinsics, frame.camera_to_world);
    fusion_ms.push_back(stats.total_ms());
    rays += stats.points_used;
    if (i == 0) first = std::move(frame);
  }

  std::size_t occupied = 0, free = 0;
  std::vector<Eigen::Vector3d> occupied_centres;
  local_map.for_each_known_cell(map::Predictions::Exclude, [&](const Eigen::Vector3i& idx, map::CellState s) {
    if (s == map::CellState::Occupied) {
      ++occupied;
      occupied_centres.push_back(local_map.cell_centre(idx));
    } else {
      ++free;
    }
  });
  std::printf("camera: %d views of %dx%d, render median %.2f ms\n", args.views, first.depth.width,
              first.depth.height, median(render_ms));
  std::printf("map: %zu rays fused, fusion median %.3f ms/frame, %zu occupied and %zu free cells of %zu\n", rays,
              median(fusion_ms), occupied, free, local_map.cell_count());

  const std::string base = args.out + "/" + name + "-" + std::to_string(args.world.seed);
  sim::SvgOptions svg;
  svg.title = name + " seed " + std::to_string(args.world.seed) + ": world, and cells the camera mapped from the start";
  sim::SvgOverlay mapped;
  mapped.points = std::move(occupied_centres);
  mapped.polyline = false;
  mapped.width_px = 1.5;
  mapped.colour = {220, 20, 60};
  mapped.label = "mapped occupied cells";
  svg.overlays.push_back(std::move(mapped));
  sim::write_world_svg(world, base + "-world.svg", svg);
  sim::write_depth_png(first.depth, base + "-depth.png", cam_options.max_depth);
  sim::write_label_png(first.labels, first.depth.width, first.depth.height, base + "-labels.png");
  map::save_octomap_bt(local_map, base + "-map.bt");
  map::save_occupied_ply(local_map, base + "-map.ply");
  std::printf("wrote %s-{world.svg,depth.png,labels.png,map.bt,map.ply}\n", base.c_str());
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  auto* cmd = app.add_subcommand("demo", "Generate a world, look around with the depth camera, map it, draw it");
  add_world_options(*cmd, args->world);
  cmd->add_option("--out", args->out, "Output directory (must exist)")->check(CLI::ExistingDirectory)
      ->capture_default_str();
  cmd->add_option("--views", args->views, "Camera views, evenly spaced in yaw")
      ->check(CLI::Range(1, 64))->capture_default_str();
  cmd->callback([args] { run_demo(*args); });
}

}  // namespace henav::cli
