// `henav report trials.jsonl... [--markdown] [--svg FILE]`: the summary table of `henav sim` from
// JSONL files (several files, e.g. the shards of a campaign, are read as their concatenation).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "henav/sim/campaign.hpp"
#include "henav/sim/report.hpp"
#include "henav/sim/trial_svg.hpp"

namespace henav::cli {
namespace {

struct ReportArgs {
  std::vector<std::string> files;
  bool markdown = false;
  std::string svg;
};

void run_report(const ReportArgs& args) {
  std::vector<sim::TrialResult> results;
  for (const std::string& f : args.files) {
    std::vector<sim::TrialResult> part = sim::read_jsonl_file(f);
    results.insert(results.end(), std::make_move_iterator(part.begin()), std::make_move_iterator(part.end()));
  }
  const auto rows = sim::summarize(results);
  std::printf("%s", args.markdown ? sim::format_markdown(rows).c_str() : sim::format_table(rows).c_str());
  if (!args.svg.empty()) {
    sim::write_campaign_svg(rows, args.svg, "henav report: " + std::to_string(results.size()) + " trials");
    std::printf("%s%s\n", args.markdown ? "\n" : "picture: ", args.svg.c_str());
  }
}

}  // namespace

void add_report_command(CLI::App& app) {
  auto args = std::make_shared<ReportArgs>();
  auto* cmd = app.add_subcommand("report", "Print the summary table of trial records (JSONL from `henav sim --out`)");
  cmd->add_option("trials", args->files, "JSONL files; several are read as their concatenation")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_flag("--markdown", args->markdown, "Print a Markdown table instead of the text table");
  cmd->add_option("--svg", args->svg, "Also draw the success and energy bar chart into this SVG file");
  cmd->callback([args] { run_report(*args); });
}

}  // namespace henav::cli
