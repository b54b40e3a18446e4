// `henav sim`: run a campaign (worlds x seeds x methods x sensing modes) of closed-loop trials in
// parallel, stream one JSON object per trial to --out, draw each trial and a bar chart into --svg,
// and print the summary table. docs/cli.md has the options and exit codes.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cli_common.hpp"
#include "henav/core/error.hpp"
#include "henav/pipeline.hpp"
#include "henav/sim/campaign.hpp"
#include "henav/sim/report.hpp"
#include "henav/sim/trial_svg.hpp"
#include "henav/sim/world_gen.hpp"

namespace henav::cli {
namespace {

struct SimArgs {
  std::vector<std::string> worlds{"room"};
  std::string seeds = "1";
  std::vector<std::string> methods{"henav"};
  std::vector<std::string> sensings{"camera"};
  int jobs = 0;
  std::string shard;
  std::string out;
  std::string svg_dir;
  std::string trace_dir;
  std::vector<double> snapshot_times;
  std::string snapshot_dir = "snapshots";
  double timeout_s = 0.0;  // 0: the TrialSpec default
  double camera_rate_hz = sim::TrialSpec{}.camera_rate_hz;
  std::string weights;
  int prediction_support = PipelineOptions{}.prediction_support_cells;
  bool geofence = false;
  bool quiet = false;
};

std::vector<std::string> method_names() { return {"henav", "ag", "ego", "esdf", "astar"}; }

template <typename T>
void reject_duplicates(const std::vector<T>& v, const std::string& option) {
  for (std::size_t i = 0; i < v.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (v[i] == v[j]) throw CLI::ValidationError(option, "\"" + v[i] + "\" is given twice");
}

// A validator from a parser that throws henav::Error: the message becomes CLI11's (exit 105).
template <typename Parse>
CLI::Validator parser_check(Parse parse, const std::string& name) {
  return CLI::Validator(
      [parse](std::string& text) -> std::string {
        try {
          parse(text);
          return {};
        } catch (const Error& e) {
          return e.message();
        }
      },
      name);
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

std::string outcome(const sim::TrialResult& r) {
  char buf[96];
  if (r.success) {
    std::snprintf(buf, sizeof buf, "success %.1f s %.0f J", r.move_time_s, r.energy_j);
    return buf;
  }
  if (r.collided) return "collision";
  if (r.timed_out) return "timeout";
  return sim::is_error_result(r) ? r.message : "failed";
}

// Progress on stderr: a bar redrawn in place on a terminal, one line per trial otherwise.
class Progress {
 public:
  Progress(std::size_t total, bool tty, bool quiet) : total_(total), tty_(tty), quiet_(quiet) {}
  void update(std::size_t done, const sim::TrialResult& last) {
    if (!last.success) ++failed_;
    if (quiet_) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (tty_) {
      const int width = 30;
      const int filled = static_cast<int>(static_cast<double>(width) * static_cast<double>(done) /
                                          static_cast<double>(std::max<std::size_t>(total_, 1)));
      std::string bar(static_cast<std::size_t>(filled), '#');
      bar.resize(width, '.');
      const double eta = done > 0 ? elapsed / static_cast<double>(done) * static_cast<double>(total_ - done) : 0.0;
      std::fprintf(stderr, "\r[%s] %zu/%zu  %zu not successful  %.0f s elapsed, ~%.0f s left  \033[K", bar.c_str(), done,
                   total_, failed_, elapsed, eta);
      if (done == total_) std::fputc('\n', stderr);
    } else {
      std::fprintf(stderr, "[%zu/%zu] %s seed %llu %s %s: %s (%.1f s)\n", done, total_, last.world.c_str(),
                   static_cast<unsigned long long>(last.seed), last.method.c_str(), last.sensing.c_str(),
                   outcome(last).c_str(), elapsed);
    }
    std::fflush(stderr);
  }

 private:
  std::size_t total_;
  bool tty_, quiet_;
  std::size_t failed_ = 0;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

void make_parent_dirs(const std::string& file) {
  const std::filesystem::path parent = std::filesystem::path(file).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (ec) throw Error(ErrorCode::IoError, "cannot create directory: " + ec.message(), parent.string());
}

void run_sim(const SimArgs& args) {
  reject_duplicates(args.worlds, "--world");
  reject_duplicates(args.methods, "--method");
  reject_duplicates(args.sensings, "--sensing");

  sim::CampaignSpec spec;
  spec.worlds.clear();
  for (const auto& w : args.worlds) spec.worlds.push_back(world_kind(w));
  spec.seeds = sim::parse_seed_list(args.seeds);
  spec.methods.clear();
  for (const auto& m : args.methods) spec.methods.push_back(*sim::parse_method(m));
  spec.sensings.clear();
  for (const auto& s : args.sensings) spec.sensings.push_back(s == "truth" ? sim::Sensing::Truth : sim::Sensing::Camera);
  if (args.timeout_s > 0.0) spec.base.timeout_s = args.timeout_s;
  spec.base.camera_rate_hz = args.camera_rate_hz;
  spec.base.weights_path = args.weights;
  spec.base.prediction_support_cells = args.prediction_support;
  spec.base.geofence = args.geofence;
  spec.base.record_path = !args.svg_dir.empty();
  spec.base.record_plans = !args.trace_dir.empty();
  spec.base.snapshot_times = args.snapshot_times;
  spec.base.snapshot_dir = args.snapshot_dir;
  const sim::Shard shard = args.shard.empty() ? sim::Shard{} : sim::parse_shard(args.shard);

  const std::vector<sim::TrialSpec> all = sim::expand_campaign(spec);
  const std::vector<sim::TrialSpec> specs = sim::select_shard(all, shard);

  // Open the outputs before spending time on trials.
  std::ofstream out;
  if (!args.out.empty()) {
    make_parent_dirs(args.out);
    out.open(args.out, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(ErrorCode::IoError, "cannot open for writing", args.out);
  }
  for (const std::string& dir :
       {args.svg_dir, args.trace_dir, args.snapshot_times.empty() ? std::string() : args.snapshot_dir}) {
    if (dir.empty()) continue;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec || !std::filesystem::is_directory(dir))
      throw Error(ErrorCode::IoError, "cannot create directory" + (ec ? ": " + ec.message() : std::string()),
                  dir);
  }

  sim::CampaignOptions options;
  options.jobs = args.jobs;
  options.keep_paths = false;
  const int jobs = std::min<int>(args.jobs > 0 ? args.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())),
                                 static_cast<int>(std::max<std::size_t>(specs.size(), 1)));
  std::fprintf(stderr, "henav sim: %zu trial%s", specs.size(), specs.size() == 1 ? "" : "s");
  if (shard.count > 1) std::fprintf(stderr, " (shard %d/%d of %zu)", shard.index, shard.count, all.size());
  std::fprintf(stderr, ": world %s, seeds %s, method %s, sensing %s; %d job%s\n", join(args.worlds).c_str(),
               args.seeds.c_str(), join(args.methods).c_str(), join(args.sensings).c_str(), jobs, jobs == 1 ? "" : "s");
  if (std::find(spec.methods.begin(), spec.methods.end(), sim::Method::Henav) != spec.methods.end() &&
      args.weights == kNoWeights)
    std::fprintf(stderr, "henav sim: --weights none: the henav method runs without network predictions\n");

  auto progress = std::make_shared<Progress>(specs.size(), isatty(fileno(stderr)) == 1, args.quiet);
  options.progress = [progress](std::size_t done, std::size_t, const sim::TrialResult& last) {
    progress->update(done, last);
  };
  std::size_t pictures = 0, traces = 0, snapshots = 0;
  options.sink = [&](std::size_t index, const sim::TrialResult& r) {
    snapshots += r.snapshots.size();
    if (out.is_open()) {
      out << sim::to_json(r) << '\n';
      out.flush();
      if (!out) throw Error(ErrorCode::IoError, "write failed", args.out);
    }
    if (!args.svg_dir.empty()) {
      const sim::TrialSpec& s = specs[index];
      const sim::World world = sim::generate_world(s.world, s.seed);
      sim::write_trial_svg(world, r, (std::filesystem::path(args.svg_dir) / sim::trial_svg_filename(r)).string());
      ++pictures;
    }
    if (!args.trace_dir.empty()) {
      const std::string path =
          (std::filesystem::path(args.trace_dir) / sim::trial_trace_filename(r)).string();
      std::ofstream trace(path, std::ios::binary | std::ios::trunc);
      for (const sim::TrialPlanEvent& e : r.plans) trace << sim::to_json(e) << '\n';
      if (!trace) throw Error(ErrorCode::IoError, "cannot write", path);
      ++traces;
    }
  };

  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<sim::TrialResult> results = sim::run_campaign(specs, options);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const auto rows = sim::summarize(results);
  std::printf("%s", sim::format_table(rows).c_str());
  std::printf("%zu trial%s in %.1f s wall time\n", results.size(), results.size() == 1 ? "" : "s", wall_s);
  if (out.is_open()) {
    out.close();
    if (!out) throw Error(ErrorCode::IoError, "write failed", args.out);
    std::printf("trials: %s\n", args.out.c_str());
  }
  if (!args.svg_dir.empty()) {
    const std::string chart = (std::filesystem::path(args.svg_dir) / "summary.svg").string();
    std::string title = "henav sim: " + join(args.worlds) + ", seeds " + args.seeds;
    if (shard.count > 1) title += ", shard " + std::to_string(shard.index) + "/" + std::to_string(shard.count);
    sim::write_campaign_svg(rows, chart, title);
    std::printf("pictures: %zu trial SVG%s and %s in %s\n", pictures, pictures == 1 ? "" : "s", "summary.svg",
                args.svg_dir.c_str());
  }
  if (!args.trace_dir.empty())
    std::printf("plan traces: %zu file%s in %s\n", traces, traces == 1 ? "" : "s", args.trace_dir.c_str());
  if (!args.snapshot_times.empty())
    std::printf("plan snapshots: %zu file%s in %s (henav replan FILE)\n", snapshots, snapshots == 1 ? "" : "s",
                args.snapshot_dir.c_str());

  std::size_t errors = 0, successes = 0;
  for (const auto& r : results) {
    if (sim::is_error_result(r)) {
      ++errors;
      std::fprintf(stderr, "henav: trial %s seed %llu %s %s raised: %s\n", r.world.c_str(),
                   static_cast<unsigned long long>(r.seed), r.method.c_str(), r.sensing.c_str(), r.message.c_str());
    }
    if (r.success) ++successes;
  }
  if (errors > 0) {
    std::fprintf(stderr, "henav: error: %zu of %zu trials raised an error (recorded as failed)\n", errors,
                 results.size());
    throw CLI::RuntimeError(kInternal);
  }
  if (!results.empty() && successes == 0) throw CLI::RuntimeError(kNotSuccessful);
}

}  // namespace

void add_sim_command(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  auto* cmd = app.add_subcommand("sim", "Run a campaign of closed-loop trials; print the summary table");
  cmd->add_option("--world", args->worlds, "World generators, comma-separated (room,corridor,forest)")
      ->delimiter(',')
      ->check(CLI::IsMember(world_names()))
      ->capture_default_str();
  cmd->add_option("--seeds", args->seeds, "Seeds: numbers and inclusive ranges, comma-separated, e.g. 1-100 or 1,5,10-12")
      ->check(parser_check([](const std::string& s) { sim::parse_seed_list(s); }, "SEEDS"))
      ->capture_default_str();
  cmd->add_option("--method", args->methods, "Methods, comma-separated (henav,ag,ego,esdf,astar)")
      ->delimiter(',')
      ->check(CLI::IsMember(method_names()))
      ->capture_default_str();
  cmd->add_option("--sensing", args->sensings, "Sensing modes, comma-separated (camera,truth)")
      ->delimiter(',')
      ->check(CLI::IsMember({"camera", "truth"}))
      ->capture_default_str();
  cmd->add_option("--jobs,-j", args->jobs, "Trials run in parallel (0: one per hardware thread)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  cmd->add_option("--shard", args->shard, "Run only shard k of n (1-based): the trials whose index % n == k-1")
      ->check(parser_check([](const std::string& s) { sim::parse_shard(s); }, "K/N"));
  cmd->add_option("--out", args->out, "Write one JSON object per trial (JSONL) to this file");
  cmd->add_option("--svg", args->svg_dir, "Write a picture per trial and summary.svg into this directory");
  cmd->add_option("--trace", args->trace_dir,
                  "Write every plan call of each trial (start, local target, status, the returned route's extent) "
                  "as <world>-<seed>-<method>-<sensing>.plans.jsonl into this directory");
  cmd->add_option("--snapshot-at", args->snapshot_times,
                  "Freeze the plan calls of the updates at these simulated times (the t of a --trace line), "
                  "comma-separated, into --snapshot-dir, for henav replan")
      ->delimiter(',')
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--snapshot-dir", args->snapshot_dir, "Directory for --snapshot-at files")->capture_default_str();
  cmd->add_option("--timeout", args->timeout_s, "Trial timeout in simulated seconds (default 60)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--camera-rate", args->camera_rate_hz, "Depth frames per simulated second (camera sensing; at most the 100 Hz control rate)")
      ->check(CLI::Range(0.1, 100.0))
      ->capture_default_str();
  cmd->add_option("--weights", args->weights, "Network weights for the henav method (.hnw; default: the shipped model, 'none': without)")
      ->check(CLI::ExistingFile | CLI::IsMember({std::string(kNoWeights)}));
  cmd->add_option("--prediction-support", args->prediction_support,
                  "henav method: keep predicted voxels within this many network cells of what the camera saw (-1: all; docs/model.md)")
      ->check(CLI::Range(-1, 64));
  cmd->add_flag("--geofence", args->geofence, "Keep every plan inside the world's x-y bounds (docs/sim.md)");
  cmd->add_flag("--quiet,-q", args->quiet, "No progress output");
  cmd->callback([args] { run_sim(*args); });
}

}  // namespace henav::cli
