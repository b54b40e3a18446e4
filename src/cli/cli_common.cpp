#include "cli_common.hpp"

namespace henav::cli {

namespace {
const std::map<std::string, sim::WorldKind>& world_kinds() {
  static const std::map<std::string, sim::WorldKind> kinds = {
      {"room", sim::WorldKind::Room},
      {"corridor", sim::WorldKind::Corridor},
      {"forest", sim::WorldKind::Forest},
  };
  return kinds;
}
}  // namespace

sim::WorldKind WorldChoice::kind() const { return world_kinds().at(name); }

sim::WorldKind world_kind(const std::string& name) { return world_kinds().at(name); }

std::vector<std::string> world_names() {
  // In the order the docs list them, not alphabetical.
  return {"room", "corridor", "forest"};
}

void add_world_options(CLI::App& app, WorldChoice& world) {
  std::vector<std::string> names;
  for (const auto& entry : world_kinds()) names.push_back(entry.first);
  app.add_option("--world", world.name, "World generator")->check(CLI::IsMember(names))->capture_default_str();
  app.add_option("--seed", world.seed, "World seed (the same seed gives the same world everywhere)")
      ->capture_default_str();
}

}  // namespace henav::cli
