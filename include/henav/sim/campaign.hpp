#pragma once
// Campaigns (issue 5 §2): worlds x seeds x methods x sensing modes, expanded into trial specs in a
// fixed order, optionally cut into shards for a cluster job array, and run in parallel on a pool of
// threads. Results come back in spec order whatever order the trials finish in, so the output of a
// campaign is the same on 1 or 16 threads, and the outputs of the n shards of a campaign,
// concatenated, hold every trial exactly once. The JSONL record format (one flat JSON object per
// trial, the TrialResult field names as keys) is written and read here too.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/sim/trial.hpp"

namespace henav::sim {

// What to run. Every combination of the four lists is one trial. `base` supplies every other
// TrialSpec field (timeout, rates, weights, tracking noise, record_path).
struct HENAV_API CampaignSpec {
  std::vector<WorldKind> worlds{WorldKind::Room};
  std::vector<std::uint64_t> seeds{1};
  std::vector<Method> methods{Method::Henav};
  std::vector<Sensing> sensings{Sensing::Camera};
  TrialSpec base;
  // Non-empty lists without duplicates, no Custom world, and a valid base.
  Status validate() const;
  std::size_t size() const { return worlds.size() * seeds.size() * methods.size() * sensings.size(); }
};

// The trials of a campaign in their fixed order: world (outermost), then sensing, then method,
// then seed (innermost), each list in the order given. The seed is innermost so that every shard
// of a round-robin split gets a similar share of every method (methods differ most in run time).
// Throws henav::Error(InvalidArgument) when the spec does not validate.
HENAV_API std::vector<TrialSpec> expand_campaign(const CampaignSpec& spec);

// Shard k of n (1-based), as in `--shard k/n`: the specs whose index i (0-based, in expansion
// order) has i % n == k - 1. The n shards are disjoint and together hold every spec.
struct HENAV_API Shard {
  int index = 1;  // k, 1..count
  int count = 1;  // n >= 1
  Status validate() const;
};

// Parses "k/n" with 1 <= k <= n. Throws henav::Error(InvalidArgument) naming the problem.
HENAV_API Shard parse_shard(std::string_view text);
HENAV_API std::vector<TrialSpec> select_shard(const std::vector<TrialSpec>& specs, Shard shard);

// Parses a seed list: comma-separated items, each a number or an inclusive range "a-b" with a <= b,
// e.g. "1-100", "7", "1,3,10-12". Duplicates and more than kMaxSeeds seeds are errors. Throws
// henav::Error(InvalidArgument) naming the bad item.
inline constexpr std::size_t kMaxSeeds = 1000000;
HENAV_API std::vector<std::uint64_t> parse_seed_list(std::string_view text);

using TrialRunner = std::function<TrialResult(const TrialSpec&)>;
// Called once per finished trial, in finishing order, never concurrently (under the campaign's
// lock): `done` of `total` trials have finished, `last` is the one that just did.
using ProgressCallback = std::function<void(std::size_t done, std::size_t total, const TrialResult& last)>;
// Called once per trial in spec order (index 0, 1, 2, ...), as soon as the trial and every trial
// before it have finished, never concurrently. Use it to stream results to a file.
using ResultSink = std::function<void(std::size_t index, const TrialResult& result)>;

struct HENAV_API CampaignOptions {
  int jobs = 0;               // worker threads; 0 = std::thread::hardware_concurrency() (at least 1)
  TrialRunner runner;         // empty = run_trial
  ProgressCallback progress;  // optional
  ResultSink sink;            // optional
  bool keep_paths = true;     // false: drop TrialResult::path and ::plans once the sink has seen them (memory)
};

// The identity fields (world, seed, method, sensing) of a spec, filled into an otherwise empty result.
HENAV_API TrialResult result_for(const TrialSpec& spec);

// Runs every spec and returns the results in spec order. A runner that throws does not stop the
// campaign: that trial becomes a failed result (success, collided and timed_out false) whose message
// starts with kTrialErrorPrefix and holds the exception's text. The identity fields of every result
// are set from its spec, whatever the runner returned. Exceptions thrown by the callbacks propagate
// (after the running trials finish and the threads are joined).
inline constexpr std::string_view kTrialErrorPrefix = "error: ";
HENAV_API std::vector<TrialResult> run_campaign(const std::vector<TrialSpec>& specs,
                                                const CampaignOptions& options = {});
HENAV_API bool is_error_result(const TrialResult& result);

// ---- JSONL ----------------------------------------------------------------------------------
// One trial as one line of JSON (no trailing newline): a flat object whose keys are exactly the
// TrialResult record fields in declaration order (world, seed, method, sensing, success, collided,
// timed_out, move_time_s, fly_time_s, drive_time_s, energy_j, mode_switches, replans,
// plan_ms_median, plan_ms_p95, esdf_ms_median, map_ms_median, ssc_ms_median, path_length_m,
// message). Doubles are written in the shortest form that reads back to the same bits
// (std::to_chars); a non-finite double is written as null and reads back as NaN.
HENAV_API std::string to_json(const TrialResult& result);
// One plan() call of a trial (TrialSpec::record_plans) as one flat JSON object, no trailing
// newline: t, stage, start_{x,y,z}, start_speed, start_mode, target_{x,y,z}, status, adopted,
// duration_s, fly_time_s, end_{x,y,z}, min_{x,y,z}, max_{x,y,z} (the returned trajectory's
// extent), message. Written by `henav sim --trace DIR`.
HENAV_API std::string to_json(const TrialPlanEvent& event);
// "<world>-<seed>-<method>-<sensing>.plans.jsonl"
HENAV_API std::string trial_trace_filename(const TrialResult& result);
// Parses one line written by to_json. Strict: one object, every field present exactly once, no
// other keys, the right JSON type per field (integers for seed, mode_switches and replans), nothing
// after the object but whitespace. Throws henav::Error(ParseError) whose message names the column
// and the problem, e.g. "column 17: expected ':' after key \"seed\"".
HENAV_API TrialResult parse_trial_json(std::string_view line);

// Writes one line per result.
HENAV_API void write_jsonl(std::ostream& out, const std::vector<TrialResult>& results);
// Reads a JSONL stream; blank lines are skipped. `source` names the stream in errors, which are
// henav::Error(ParseError) with context "<source>:<line>".
HENAV_API std::vector<TrialResult> read_jsonl(std::istream& in, const std::string& source = "<stream>");
// Throws henav::Error(IoError) when the file cannot be read or written.
HENAV_API std::vector<TrialResult> read_jsonl_file(const std::string& path);
HENAV_API void write_jsonl_file(const std::string& path, const std::vector<TrialResult>& results);

}  // namespace henav::sim
