// `henav world`: generate a seeded world, print what it holds, optionally draw it.
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>

#include "cli_common.hpp"
#include "henav/sim/svg.hpp"
#include "henav/sim/world_gen.hpp"

namespace henav::cli {
namespace {

struct WorldArgs {
  WorldChoice world;
  std::string svg;
};

void run_world(const WorldArgs& args) {
  const auto t0 = std::chrono::steady_clock::now();
  const sim::World world = sim::generate_world(args.world.kind(), args.world.seed);
  const double gen_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  std::map<sim::SemanticClass, int> per_class;
  for (const auto& p : world.obstacles()) ++per_class[p.cls];
  std::printf("world %s  seed %llu  used_seed %llu  reseeds %d  hash %016llx\n",
              std::string(to_string(world.kind())).c_str(), static_cast<unsigned long long>(world.seed()),
              static_cast<unsigned long long>(world.used_seed()), world.reseeds(),
              static_cast<unsigned long long>(world.hash()));
  const Aabb& b = world.bounds();
  std::printf("bounds [%.1f %.1f %.1f] .. [%.1f %.1f %.1f] m\n", b.min.x(), b.min.y(), b.min.z(), b.max.x(),
              b.max.y(), b.max.z());
  std::printf("start (%.2f %.2f %.2f)  goal (%.2f %.2f %.2f)\n", world.start().x(), world.start().y(),
              world.start().z(), world.goal().x(), world.goal().y(), world.goal().z());
  std::printf("obstacles %zu:", world.obstacles().size());
  for (const auto& [cls, n] : per_class) std::printf(" %s %d", std::string(to_string(cls)).c_str(), n);
  std::printf("\ngenerated in %.1f ms (path proof included)\n", gen_ms);
  if (!args.svg.empty()) {
    sim::SvgOptions svg;
    svg.title = std::string(to_string(world.kind())) + " seed " + std::to_string(world.seed());
    sim::write_world_svg(world, args.svg, svg);
    std::printf("picture %s\n", args.svg.c_str());
  }
}

}  // namespace

void add_world_command(CLI::App& app) {
  auto args = std::make_shared<WorldArgs>();
  auto* cmd = app.add_subcommand("world", "Generate a seeded world and describe it");
  add_world_options(*cmd, args->world);
  cmd->add_option("--svg", args->svg, "Write a top/side view of the world to this SVG file");
  cmd->callback([args] { run_world(*args); });
}

}  // namespace henav::cli
