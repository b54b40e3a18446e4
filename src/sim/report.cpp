#include "henav/sim/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <tuple>

#include "henav/core/error.hpp"
#include "henav/sim/campaign.hpp"

namespace henav::sim {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void drop_nan(std::vector<double>& v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
}

int rank_of(const std::string& name, std::initializer_list<const char*> order) {
  int i = 0;
  for (const char* o : order) {
    if (name == o) return i;
    ++i;
  }
  return i;
}

using Key = std::tuple<int, std::string, int, std::string, int, std::string>;

Key key_of(const TrialResult& r) {
  return {rank_of(r.world, {"room", "corridor", "forest"}), r.world, rank_of(r.sensing, {"camera", "truth"}),
          r.sensing, rank_of(r.method, {"henav", "ag", "ego", "esdf", "astar"}), r.method};
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

std::string fixed(double v, int decimals) {
  if (std::isnan(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string percent(double fraction) { return fixed(100.0 * fraction, 1); }

std::string ci_text(const Interval& ci) { return percent(ci.lo) + "-" + percent(ci.hi); }

}  // namespace

Interval wilson_interval(std::size_t successes, std::size_t n, double z) {
  if (successes > n)
    throw Error(ErrorCode::InvalidArgument, "successes (" + std::to_string(successes) + ") > n (" + std::to_string(n) + ")",
                "wilson_interval");
  if (!(z > 0.0)) throw Error(ErrorCode::InvalidArgument, "z must be > 0", "wilson_interval");
  if (n == 0) return {0.0, 1.0};
  const double nn = static_cast<double>(n);
  const double p = static_cast<double>(successes) / nn;
  const double z2 = z * z;
  const double denom = 1.0 + z2 / nn;
  const double centre = (p + z2 / (2.0 * nn)) / denom;
  const double half = z / denom * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn));
  Interval ci{std::max(0.0, centre - half), std::min(1.0, centre + half)};
  // Exact ends for 0 and n successes (the formula gives them up to rounding).
  if (successes == 0) ci.lo = 0.0;
  if (successes == n) ci.hi = 1.0;
  return ci;
}

double median(std::vector<double> values) {
  drop_nan(values);
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

double percentile(std::vector<double> values, double p) {
  if (!(p >= 0.0 && p <= 1.0)) throw Error(ErrorCode::InvalidArgument, "p must be in [0, 1]", "percentile");
  drop_nan(values);
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const double rank = p * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  const double frac = rank - static_cast<double>(lo);
  return values[lo] + frac * (values[hi] - values[lo]);
}

std::vector<SummaryRow> summarize(const std::vector<TrialResult>& results) {
  std::map<Key, std::vector<const TrialResult*>> groups;
  for (const TrialResult& r : results) groups[key_of(r)].push_back(&r);
  std::vector<SummaryRow> rows;
  rows.reserve(groups.size());
  for (const auto& [key, trials] : groups) {
    SummaryRow row;
    row.world = trials.front()->world;
    row.sensing = trials.front()->sensing;
    row.method = trials.front()->method;
    row.n = trials.size();
    std::vector<double> move, fly, drive, energy, length, switches, plan_med, plan_p95, esdf, map_ms, ssc;
    for (const TrialResult* t : trials) {
      if (t->success) {
        ++row.successes;
        move.push_back(t->move_time_s);
        fly.push_back(t->fly_time_s);
        drive.push_back(t->drive_time_s);
        energy.push_back(t->energy_j);
        length.push_back(t->path_length_m);
        switches.push_back(static_cast<double>(t->mode_switches));
      } else if (t->collided) {
        ++row.collisions;
      } else if (t->timed_out) {
        ++row.timeouts;
      } else {
        ++row.other_failures;
        if (is_error_result(*t)) ++row.errors;
      }
      if (t->replans > 0) {
        plan_med.push_back(t->plan_ms_median);
        plan_p95.push_back(t->plan_ms_p95);
      }
      if (t->esdf_ms_median > 0.0) esdf.push_back(t->esdf_ms_median);
      if (t->map_ms_median > 0.0) map_ms.push_back(t->map_ms_median);
      if (t->ssc_ms_median > 0.0) ssc.push_back(t->ssc_ms_median);
    }
    row.success_rate = static_cast<double>(row.successes) / static_cast<double>(row.n);
    row.success_ci = wilson_interval(row.successes, row.n);
    row.move_time_s = mean(move);
    row.fly_time_s = mean(fly);
    row.drive_time_s = mean(drive);
    row.energy_j = mean(energy);
    row.path_length_m = mean(length);
    row.mode_switches = mean(switches);
    row.plan_ms_median = median(plan_med);
    row.plan_ms_p95 = median(plan_p95);
    row.esdf_ms_median = median(esdf);
    row.map_ms_median = median(map_ms);
    row.ssc_ms_median = median(ssc);
    rows.push_back(std::move(row));
  }
  return rows;
}

namespace {

struct Column {
  const char* header;
  bool left;  // left-aligned (text) or right-aligned (numbers)
};

const std::vector<Column>& columns() {
  static const std::vector<Column> c = {
      {"method", true},       {"n", false},           {"success", false},      {"95% CI", false},
      {"move s", false},      {"fly s", false},       {"drive s", false},      {"energy J", false},
      {"plan med ms", false}, {"plan p95 ms", false}, {"esdf ms", false},      {"coll", false},
      {"t/o", false},         {"other", false},
  };
  return c;
}

std::vector<std::string> cells(const SummaryRow& r) {
  return {r.method,
          std::to_string(r.n),
          percent(r.success_rate) + " %",
          "[" + percent(r.success_ci.lo) + ", " + percent(r.success_ci.hi) + "]",
          fixed(r.move_time_s, 2),
          fixed(r.fly_time_s, 2),
          fixed(r.drive_time_s, 2),
          fixed(r.energy_j, 1),
          fixed(r.plan_ms_median, 2),
          fixed(r.plan_ms_p95, 2),
          fixed(r.esdf_ms_median, 2),
          std::to_string(r.collisions),
          std::to_string(r.timeouts),
          std::to_string(r.other_failures)};
}

}  // namespace

std::string format_table(const std::vector<SummaryRow>& rows) {
  std::string out;
  if (rows.empty()) return "no trials\n";
  const auto& cols = columns();
  std::size_t i = 0;
  while (i < rows.size()) {
    std::size_t j = i;
    while (j < rows.size() && rows[j].world == rows[i].world && rows[j].sensing == rows[i].sensing) ++j;
    std::vector<std::vector<std::string>> table;
    for (std::size_t k = i; k < j; ++k) table.push_back(cells(rows[k]));
    std::vector<std::size_t> width(cols.size());
    for (std::size_t c = 0; c < cols.size(); ++c) {
      width[c] = std::string(cols[c].header).size();
      for (const auto& line : table) width[c] = std::max(width[c], line[c].size());
    }
    if (!out.empty()) out += '\n';
    out += rows[i].world + ", " + rows[i].sensing + " sensing\n";
    auto emit = [&](const std::vector<std::string>& line) {
      std::string s;
      for (std::size_t c = 0; c < cols.size(); ++c) {
        const std::string& v = line[c];
        const std::string pad(width[c] - v.size(), ' ');
        if (c > 0) s += "  ";
        s += cols[c].left ? v + pad : pad + v;
      }
      while (!s.empty() && s.back() == ' ') s.pop_back();
      out += s + '\n';
    };
    std::vector<std::string> header;
    for (const Column& c : cols) header.push_back(c.header);
    emit(header);
    for (const auto& line : table) emit(line);
    i = j;
  }
  out += "success: 95 % Wilson interval; move/fly/drive/energy: means over successful trials; "
         "plan: median over trials of each trial's median / p95 replan time\n";
  return out;
}

std::string format_markdown(const std::vector<SummaryRow>& rows) {
  std::string out =
      "| world | sensing | method | n | success | 95 % CI | move (s) | fly (s) | drive (s) | energy (J) | "
      "plan median (ms) | plan p95 (ms) | ESDF (ms) | collisions | timeouts | other |\n"
      "|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n";
  for (const SummaryRow& r : rows) {
    out += "| " + r.world + " | " + r.sensing + " | " + r.method + " | " + std::to_string(r.n) + " | " +
           percent(r.success_rate) + " % | " + ci_text(r.success_ci) + " % | " + fixed(r.move_time_s, 2) + " | " +
           fixed(r.fly_time_s, 2) + " | " + fixed(r.drive_time_s, 2) + " | " + fixed(r.energy_j, 1) + " | " +
           fixed(r.plan_ms_median, 2) + " | " + fixed(r.plan_ms_p95, 2) + " | " + fixed(r.esdf_ms_median, 2) +
           " | " + std::to_string(r.collisions) + " | " + std::to_string(r.timeouts) + " | " +
           std::to_string(r.other_failures) + " |\n";
  }
  return out;
}

}  // namespace henav::sim
