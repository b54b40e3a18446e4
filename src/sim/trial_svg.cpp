#include "henav/sim/trial_svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "henav/core/error.hpp"
#include "svg_text.hpp"

namespace henav::sim {

namespace {

using svg_text::escape;
using svg_text::hex;
using svg_text::num;

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw Error(ErrorCode::IoError, "cannot open for writing", path);
  f << text;
  f.close();
  if (!f) throw Error(ErrorCode::IoError, "write failed", path);
}

SvgOverlay marker_overlay(std::vector<Eigen::Vector3d> points, Rgb colour, double width, std::string label) {
  SvgOverlay o;
  o.points = std::move(points);
  o.colour = colour;
  o.width_px = width;
  o.polyline = false;
  o.label = std::move(label);
  return o;
}

}  // namespace

std::vector<SvgOverlay> trial_overlays(const TrialResult& r, const TrialSvgOptions& opt) {
  std::vector<SvgOverlay> out;
  const auto& path = r.path;
  bool ground_labelled = false, aerial_labelled = false;
  std::vector<Eigen::Vector3d> takeoffs, landings;
  std::size_t i = 0;
  while (i < path.size()) {
    const plan::Mode mode = path[i].mode;
    std::size_t j = i;
    while (j + 1 < path.size() && path[j + 1].mode == mode) ++j;
    SvgOverlay seg;
    seg.polyline = true;
    seg.width_px = opt.path_width_px;
    const bool aerial = mode == plan::Mode::Aerial;
    seg.colour = aerial ? opt.aerial_colour : opt.ground_colour;
    bool& labelled = aerial ? aerial_labelled : ground_labelled;
    if (!labelled) seg.label = aerial ? "aerial" : "ground";
    labelled = true;
    // Runs share their boundary sample so the drawn line has no gap.
    const std::size_t first = i > 0 ? i - 1 : i;
    for (std::size_t k = first; k <= j; ++k) seg.points.push_back(path[k].p);
    if (seg.points.size() == 1) seg.points.push_back(seg.points.front());
    out.push_back(std::move(seg));
    if (i > 0) {
      // A switch between samples i-1 and i: mark where the robot left the old mode.
      (aerial ? takeoffs : landings).push_back(path[i - 1].p);
    }
    i = j + 1;
  }
  if (!takeoffs.empty()) out.push_back(marker_overlay(std::move(takeoffs), opt.takeoff_colour, 3.0, "take-off"));
  if (!landings.empty()) out.push_back(marker_overlay(std::move(landings), opt.landing_colour, 3.0, "landing"));
  if (r.collided) {
    std::optional<Eigen::Vector3d> at = r.collision_point;
    if (!at && !path.empty()) at = path.back().p;
    if (at) out.push_back(marker_overlay({*at}, opt.collision_colour, 5.0, "collision"));
  }
  return out;
}

std::string trial_title(const TrialResult& r) {
  std::string outcome;
  char buf[128];
  if (r.success) {
    std::snprintf(buf, sizeof buf, "success in %.1f s, %.0f J (fly %.1f s, drive %.1f s)", r.move_time_s, r.energy_j,
                  r.fly_time_s, r.drive_time_s);
    outcome = buf;
  } else if (r.collided) {
    std::snprintf(buf, sizeof buf, "collision after %.1f s", r.move_time_s);
    outcome = buf;
  } else if (r.timed_out) {
    std::snprintf(buf, sizeof buf, "timeout after %.1f s", r.move_time_s);
    outcome = buf;
  } else {
    outcome = "failed";
    if (!r.message.empty()) outcome += ": " + r.message;
  }
  return r.world + " seed " + std::to_string(r.seed) + ", " + r.method + ", " + r.sensing + ": " + outcome;
}

std::string trial_svg(const World& world, const TrialResult& result, const TrialSvgOptions& options) {
  SvgOptions svg = options.base;
  if (svg.title.empty()) svg.title = trial_title(result);
  std::vector<SvgOverlay> overlays = trial_overlays(result, options);
  svg.overlays.insert(svg.overlays.end(), std::make_move_iterator(overlays.begin()),
                      std::make_move_iterator(overlays.end()));
  return world_svg(world, svg);
}

void write_trial_svg(const World& world, const TrialResult& result, const std::string& path,
                     const TrialSvgOptions& options) {
  write_text(path, trial_svg(world, result, options));
}

std::string trial_svg_filename(const TrialResult& r) {
  return r.world + "-" + std::to_string(r.seed) + "-" + r.method + "-" + r.sensing + ".svg";
}

Rgb method_colour(const std::string& method) noexcept {
  if (method == "henav") return {214, 39, 40};
  if (method == "ag") return {255, 127, 14};
  if (method == "ego") return {31, 119, 180};
  if (method == "esdf") return {44, 160, 44};
  if (method == "astar") return {148, 103, 189};
  // Anything else: a stable grey from the name.
  unsigned h = 0;
  for (char c : method) h = h * 31u + static_cast<unsigned char>(c);
  const auto g = static_cast<std::uint8_t>(90 + h % 100);
  return {g, g, g};
}

namespace {

// The smallest 1, 2 or 5 times a power of ten that is >= v (v > 0).
double nice_ceiling(double v) {
  if (!(v > 0.0) || !std::isfinite(v)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= v * (1.0 - 1e-12)) return m * p;
  return 10.0 * p;
}

}  // namespace

std::string campaign_svg(const std::vector<SummaryRow>& rows, const std::string& title) {
  // Panels: one per (world, sensing) group, each with a success chart and an energy chart.
  struct Group {
    std::string name;
    std::vector<const SummaryRow*> rows;
  };
  std::vector<Group> groups;
  for (const SummaryRow& r : rows) {
    const std::string name = r.world + ", " + r.sensing;
    if (groups.empty() || groups.back().name != name) groups.push_back({name, {}});
    groups.back().rows.push_back(&r);
  }
  std::size_t max_bars = 1;
  double max_energy = 0.0;
  for (const Group& g : groups) max_bars = std::max(max_bars, g.rows.size());
  for (const SummaryRow& r : rows)
    if (std::isfinite(r.energy_j)) max_energy = std::max(max_energy, r.energy_j);
  const double energy_top = nice_ceiling(max_energy);

  const double bar_w = 28, gap = 12, chart_h = 180, axis_w = 56, chart_gap = 40, margin = 20;
  const double chart_w = std::max(230.0, static_cast<double>(max_bars) * (bar_w + gap) + gap);
  const double title_h = title.empty() ? 0 : 28;
  const double panel_h = chart_h + 80;
  const double width = 2 * margin + 2 * (axis_w + chart_w) + chart_gap;
  const double legend_y = margin + title_h + static_cast<double>(groups.size()) * panel_h + 10;
  const double height = legend_y + 30;

  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(width) << "\" height=\"" << num(height)
    << "\" viewBox=\"0 0 " << num(width) << ' ' << num(height) << "\">\n";
  s << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  if (!title.empty())
    s << "<text x=\"" << num(margin) << "\" y=\"" << num(margin + 14) << "\" font-size=\"16\">" << escape(title)
      << "</text>\n";
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    const Group& g = groups[gi];
    const double top = margin + title_h + static_cast<double>(gi) * panel_h + 44;
    const double base = top + chart_h;
    s << "<text class=\"panel\" x=\"" << num(margin) << "\" y=\"" << num(top - 28) << "\" font-size=\"14\">"
      << escape(g.name) << "</text>\n";
    for (int chart = 0; chart < 2; ++chart) {
      const double left = margin + axis_w + static_cast<double>(chart) * (chart_w + axis_w + chart_gap);
      const double vmax = chart == 0 ? 1.0 : energy_top;
      // Axes, ticks and caption.
      s << "<line x1=\"" << num(left) << "\" y1=\"" << num(top) << "\" x2=\"" << num(left) << "\" y2=\"" << num(base)
        << "\" stroke=\"black\"/>\n";
      s << "<line x1=\"" << num(left) << "\" y1=\"" << num(base) << "\" x2=\"" << num(left + chart_w) << "\" y2=\""
        << num(base) << "\" stroke=\"black\"/>\n";
      for (int t = 0; t <= 4; ++t) {
        const double v = vmax * t / 4.0;
        const double y = base - chart_h * t / 4.0;
        char label[32];
        if (chart == 0) std::snprintf(label, sizeof label, "%.0f %%", 100.0 * v);
        else std::snprintf(label, sizeof label, "%.0f", v);
        s << "<line x1=\"" << num(left - 4) << "\" y1=\"" << num(y) << "\" x2=\"" << num(left + chart_w) << "\" y2=\""
          << num(y) << "\" stroke=\"#dddddd\"/>\n";
        s << "<text x=\"" << num(left - 6) << "\" y=\"" << num(y + 4) << "\" font-size=\"10\" text-anchor=\"end\">"
          << label << "</text>\n";
      }
      s << "<text x=\"" << num(left + chart_w / 2) << "\" y=\"" << num(top - 10) << "\" font-size=\"12\" "
        << "text-anchor=\"middle\">"
        << (chart == 0 ? "success rate, 95 % Wilson interval" : "mean energy (J) of successful trials") << "</text>\n";
      for (std::size_t k = 0; k < g.rows.size(); ++k) {
        const SummaryRow& r = *g.rows[k];
        const double x = left + gap + static_cast<double>(k) * (bar_w + gap);
        const double v = chart == 0 ? r.success_rate : r.energy_j;
        const std::string cls = chart == 0 ? "bar success" : "bar energy";
        const double h = std::isfinite(v) ? std::clamp(v / vmax, 0.0, 1.0) * chart_h : 0.0;
        char tip[160];
        if (chart == 0)
          std::snprintf(tip, sizeof tip, "%s: %zu/%zu = %.1f %% [%.1f, %.1f]", r.method.c_str(), r.successes, r.n,
                        100.0 * r.success_rate, 100.0 * r.success_ci.lo, 100.0 * r.success_ci.hi);
        else if (std::isfinite(v))
          std::snprintf(tip, sizeof tip, "%s: %.1f J", r.method.c_str(), v);
        else
          std::snprintf(tip, sizeof tip, "%s: no successful trial", r.method.c_str());
        s << "<rect class=\"" << cls << "\" data-method=\"" << escape(r.method) << "\" x=\"" << num(x) << "\" y=\""
          << num(base - h) << "\" width=\"" << num(bar_w) << "\" height=\"" << num(h) << "\" fill=\""
          << hex(method_colour(r.method)) << "\"><title>" << escape(tip) << "</title></rect>\n";
        if (chart == 0) {
          const double cx = x + bar_w / 2;
          const double y_lo = base - r.success_ci.lo * chart_h, y_hi = base - r.success_ci.hi * chart_h;
          s << "<path class=\"ci\" data-method=\"" << escape(r.method) << "\" d=\"M" << num(cx) << ',' << num(y_lo)
            << " V" << num(y_hi) << " M" << num(cx - 6) << ',' << num(y_lo) << " H" << num(cx + 6) << " M"
            << num(cx - 6) << ',' << num(y_hi) << " H" << num(cx + 6) << "\" stroke=\"black\" fill=\"none\"/>\n";
        }
        s << "<text x=\"" << num(x + bar_w / 2) << "\" y=\"" << num(base + 14) << "\" font-size=\"10\" "
          << "text-anchor=\"middle\">" << escape(r.method) << "</text>\n";
        char value[32];
        if (chart == 0) std::snprintf(value, sizeof value, "%.0f %%", 100.0 * r.success_rate);
        else if (std::isfinite(v)) std::snprintf(value, sizeof value, "%.0f", v);
        else std::snprintf(value, sizeof value, "-");
        s << "<text x=\"" << num(x + bar_w / 2) << "\" y=\"" << num(base + 26) << "\" font-size=\"9\" "
          << "text-anchor=\"middle\">" << value << "</text>\n";
      }
    }
  }
  // Legend: one swatch per method present.
  std::vector<std::string> methods;
  for (const SummaryRow& r : rows)
    if (std::find(methods.begin(), methods.end(), r.method) == methods.end()) methods.push_back(r.method);
  double x = margin;
  for (const std::string& m : methods) {
    s << "<rect class=\"legend\" x=\"" << num(x) << "\" y=\"" << num(legend_y) << "\" width=\"12\" height=\"12\" fill=\""
      << hex(method_colour(m)) << "\"/>\n";
    s << "<text x=\"" << num(x + 16) << "\" y=\"" << num(legend_y + 11) << "\" font-size=\"12\">" << escape(m)
      << "</text>\n";
    x += 28 + 8.0 * static_cast<double>(m.size());
  }
  if (rows.empty())
    s << "<text x=\"" << num(margin) << "\" y=\"" << num(legend_y) << "\" font-size=\"12\">no trials</text>\n";
  s << "</svg>\n";
  return s.str();
}

void write_campaign_svg(const std::vector<SummaryRow>& rows, const std::string& path, const std::string& title) {
  write_text(path, campaign_svg(rows, title));
}

}  // namespace henav::sim
