#pragma once
// Campaign summaries (issue 5 §4): one row per world, sensing mode and method, printed in the
// layout of the paper's Fig. 5 (success rate, moving time, planning time per scene and method)
// and Table V (flying time, driving time, total energy), as a text table or as Markdown.
//
// Definitions (docs/sim.md, "Campaigns, reports and pictures"):
// - success rate: successes / n, with the 95 % Wilson score interval (z = 1.959964).
// - move, fly, drive time and energy: arithmetic means over the *successful* trials of the row
//   (a failed trial stops early at its collision or timeout, so its times are not comparable);
//   NaN ("-" in the tables) when no trial succeeded.
// - plan time: per trial the record holds the median and the 95th percentile of its replans. The
//   row's "plan med" is the median over trials of the per-trial medians, its "plan p95" the median
//   over trials of the per-trial 95th percentiles ("in a typical trial, 95 % of replans took at
//   most this"). Every trial with at least one replan counts, failed or not, since the planning
//   time does not depend on how the trial ended. ESDF, map and SSC times likewise (median over
//   trials with a non-zero value of the per-trial median).
// - medians of an even count are the mean of the two middle values; percentiles interpolate
//   linearly between order statistics (rank p * (n - 1), "type 7").
#include <cstddef>
#include <string>
#include <vector>

#include "henav/export.hpp"
#include "henav/sim/trial.hpp"

namespace henav::sim {

struct Interval {
  double lo = 0.0;
  double hi = 1.0;
};

inline constexpr double kZ95 = 1.959963984540054;  // two-sided 95 % normal quantile

// The Wilson score interval for `successes` of `n` Bernoulli trials. n == 0 gives [0, 1].
// Throws henav::Error(InvalidArgument) when successes > n or z <= 0.
HENAV_API Interval wilson_interval(std::size_t successes, std::size_t n, double z = kZ95);
// NaN for an empty input; NaN values in the input are ignored.
HENAV_API double median(std::vector<double> values);
// p in [0, 1]; NaN for an empty input; NaN values are ignored.
HENAV_API double percentile(std::vector<double> values, double p);

struct SummaryRow {
  std::string world;
  std::string sensing;
  std::string method;
  std::size_t n = 0;
  std::size_t successes = 0;
  std::size_t collisions = 0;
  std::size_t timeouts = 0;
  std::size_t other_failures = 0;  // neither success, collision nor timeout (e.g. a planner gave up, an error)
  std::size_t errors = 0;          // of those, trials whose runner raised an exception
  double success_rate = 0.0;       // successes / n
  Interval success_ci;             // 95 % Wilson
  double move_time_s = 0.0;        // means over successful trials (NaN when none)
  double fly_time_s = 0.0;
  double drive_time_s = 0.0;
  double energy_j = 0.0;
  double path_length_m = 0.0;
  double mode_switches = 0.0;
  double plan_ms_median = 0.0;     // median over trials of the per-trial medians (NaN when no replans)
  double plan_ms_p95 = 0.0;        // median over trials of the per-trial p95
  double esdf_ms_median = 0.0;     // NaN when no trial reports one
  double map_ms_median = 0.0;
  double ssc_ms_median = 0.0;
};

// Groups by (world, sensing, method). Rows are ordered by world (room, corridor, forest, then
// others by name), sensing (camera, truth, others) and method (henav, ag, ego, esdf, astar, others).
HENAV_API std::vector<SummaryRow> summarize(const std::vector<TrialResult>& results);

// Fixed-width text: one block per world and sensing mode, one line per method.
HENAV_API std::string format_table(const std::vector<SummaryRow>& rows);
// One GitHub-flavoured Markdown table with world and sensing columns.
HENAV_API std::string format_markdown(const std::vector<SummaryRow>& rows);

}  // namespace henav::sim
