// henav: the command-line program. Thin: parse into the library's options, call the public API.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "cli_common.hpp"
#include "henav/core/error.hpp"
#include "henav/version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"henav: navigation for aerial-ground robots (HE-Nav)", "henav"};
  app.set_version_flag("--version", std::string("henav ") + henav::kVersionString);
  app.require_subcommand(1);
  auto* version = app.add_subcommand("version", "Print the version");
  version->callback([] { std::printf("henav %s\n", henav::kVersionString); });
  henav::cli::add_demo_command(app);
  henav::cli::add_world_command(app);
  henav::cli::add_info_command(app);
  henav::cli::add_sim_command(app);
  henav::cli::add_report_command(app);
  henav::cli::add_dataset_command(app);
  henav::cli::add_replan_command(app);
  henav::cli::add_eval_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const henav::Error& e) {
    std::fprintf(stderr, "henav: error: %s\n", e.what());
    return henav::cli::kInvalidInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "henav: error: %s\n", e.what());
    return henav::cli::kInternal;
  }
  return henav::cli::kOk;
}
