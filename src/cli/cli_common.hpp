#pragma once
// Shared pieces of the henav subcommands: the world choice and the exit codes of docs/cli.md.
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "henav/sim/world.hpp"

namespace henav::cli {

enum ExitCode : int { kOk = 0, kInternal = 1, kInvalidInput = 2, kNotSuccessful = 3 };

struct WorldChoice {
  std::string name = "room";
  std::uint64_t seed = 1;
  sim::WorldKind kind() const;
};

// "room" -> WorldKind::Room (std::out_of_range for other names); the names in documentation order.
sim::WorldKind world_kind(const std::string& name);
std::vector<std::string> world_names();

// Adds `--world` (room|corridor|forest) and `--seed` to a subcommand.
void add_world_options(CLI::App& app, WorldChoice& world);

void add_demo_command(CLI::App& app);
void add_world_command(CLI::App& app);
void add_info_command(CLI::App& app);
void add_sim_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_eval_command(CLI::App& app);
void add_dataset_command(CLI::App& app);
void add_replan_command(CLI::App& app);

}  // namespace henav::cli
