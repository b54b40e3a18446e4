#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/sim/campaign.hpp"
#include "henav/sim/report.hpp"
#include "henav/sim/trial_svg.hpp"

using namespace henav::sim;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// A small XML well-formedness check: balanced and properly nested elements, quoted attributes
// without '<', no stray '<' or '&' in text, one root element. Returns "" or what is wrong.
std::string xml_problem(const std::string& s) {
  std::vector<std::string> stack;
  std::size_t i = 0;
  int roots = 0;
  auto is_name = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == ':'; };
  auto check_text = [&](std::size_t a, std::size_t b) -> std::string {
    for (std::size_t k = a; k < b; ++k) {
      if (s[k] == '>') return "stray '>' at " + std::to_string(k);
      if (s[k] == '&') {
        const std::size_t semi = s.find(';', k);
        const std::string ent = s.substr(k, semi == std::string::npos ? 0 : semi - k + 1);
        if (ent != "&amp;" && ent != "&lt;" && ent != "&gt;" && ent != "&quot;" && ent != "&apos;")
          return "bad entity at " + std::to_string(k);
      }
    }
    return "";
  };
  while (i < s.size()) {
    const std::size_t lt = s.find('<', i);
    const std::size_t text_end = lt == std::string::npos ? s.size() : lt;
    if (std::string p = check_text(i, text_end); !p.empty()) return p;
    if (stack.empty() && s.substr(i, text_end - i).find_first_not_of(" \n\t") != std::string::npos)
      return "text outside the root";
    if (lt == std::string::npos) break;
    std::size_t k = lt + 1;
    const bool closing = k < s.size() && s[k] == '/';
    if (closing) ++k;
    const std::size_t name_start = k;
    while (k < s.size() && is_name(s[k])) ++k;
    const std::string name = s.substr(name_start, k - name_start);
    if (name.empty()) return "empty tag name at " + std::to_string(lt);
    if (closing) {
      if (k >= s.size() || s[k] != '>') return "bad closing tag " + name;
      if (stack.empty() || stack.back() != name) return "mismatched </" + name + ">";
      stack.pop_back();
      i = k + 1;
      continue;
    }
    // Attributes.
    bool self_closing = false;
    for (;;) {
      while (k < s.size() && std::isspace(static_cast<unsigned char>(s[k]))) ++k;
      if (k >= s.size()) return "unterminated tag " + name;
      if (s[k] == '>') { ++k; break; }
      if (s[k] == '/' && k + 1 < s.size() && s[k + 1] == '>') { self_closing = true; k += 2; break; }
      const std::size_t an = k;
      while (k < s.size() && is_name(s[k])) ++k;
      if (k == an) return "bad attribute in " + name + " at " + std::to_string(k);
      if (k >= s.size() || s[k] != '=' || k + 1 >= s.size() || s[k + 1] != '"') return "unquoted attribute in " + name;
      const std::size_t close = s.find('"', k + 2);
      if (close == std::string::npos) return "unterminated attribute in " + name;
      if (s.substr(k + 2, close - k - 2).find('<') != std::string::npos) return "'<' in attribute of " + name;
      if (std::string p = check_text(k + 2, close); !p.empty()) return p;
      k = close + 1;
    }
    if (stack.empty()) ++roots;
    if (!self_closing) stack.push_back(name);
    i = k;
  }
  if (!stack.empty()) return "unclosed <" + stack.back() + ">";
  if (roots != 1) return std::to_string(roots) + " root elements";
  return "";
}

TrialResult trial(const std::string& world, const std::string& method, bool success, double move, double energy,
                  int replans = 0, double plan_med = 0, double plan_p95 = 0) {
  TrialResult r;
  r.world = world;
  r.method = method;
  r.sensing = "camera";
  r.success = success;
  r.move_time_s = move;
  r.fly_time_s = move / 4;
  r.drive_time_s = move - move / 4;
  r.energy_j = energy;
  r.replans = replans;
  r.plan_ms_median = plan_med;
  r.plan_ms_p95 = plan_p95;
  return r;
}

}  // namespace

TEST(XmlCheck, CatchesBrokenDocuments) {
  EXPECT_EQ(xml_problem("<svg><rect a=\"1\"/></svg>"), "");
  EXPECT_NE(xml_problem("<svg><rect a=\"1\"></svg>"), "");
  EXPECT_NE(xml_problem("<svg><rect a=1/></svg>"), "");
  EXPECT_NE(xml_problem("<svg>a & b</svg>"), "");
  EXPECT_NE(xml_problem("<svg></svg><svg></svg>"), "");
  EXPECT_NE(xml_problem("<svg>"), "");
}

// ---- statistics ---------------------------------------------------------------------------------

TEST(Stats, WilsonInterval) {
  // Reference values from the closed form (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n).
  struct Case {
    std::size_t x, n;
    double lo, hi;
  };
  const Case cases[] = {
      {98, 100, 0.929988209271, 0.994498032450}, {99, 100, 0.945513803821, 0.998232567936},
      {5, 10, 0.236593090513, 0.763406909487},   {3, 4, 0.300641842582, 0.954412739190},
      {0, 1, 0.0, 0.793450685623},              {1, 1, 0.206549314377, 1.0},
  };
  for (const Case& c : cases) {
    const Interval ci = wilson_interval(c.x, c.n);
    EXPECT_NEAR(ci.lo, c.lo, 1e-11) << c.x << "/" << c.n;
    EXPECT_NEAR(ci.hi, c.hi, 1e-11) << c.x << "/" << c.n;
  }
  // 0 of n: [0, z^2 / (n + z^2)]; n of n: [n / (n + z^2), 1].
  const double z2 = kZ95 * kZ95;
  EXPECT_EQ(wilson_interval(0, 10).lo, 0.0);
  EXPECT_NEAR(wilson_interval(0, 10).hi, z2 / (10 + z2), 1e-15);
  EXPECT_NEAR(wilson_interval(10, 10).lo, 10 / (10 + z2), 1e-15);
  EXPECT_EQ(wilson_interval(10, 10).hi, 1.0);
  // Symmetric about 1/2.
  const Interval a = wilson_interval(3, 17), b = wilson_interval(14, 17);
  EXPECT_NEAR(a.lo, 1 - b.hi, 1e-14);
  EXPECT_NEAR(a.hi, 1 - b.lo, 1e-14);
  // A wider z gives a wider interval.
  EXPECT_LT(wilson_interval(7, 10, 2.5758).lo, wilson_interval(7, 10).lo);
  EXPECT_EQ(wilson_interval(0, 0).lo, 0.0);
  EXPECT_EQ(wilson_interval(0, 0).hi, 1.0);
  EXPECT_THROW(wilson_interval(3, 2), henav::Error);
  EXPECT_THROW(wilson_interval(1, 2, 0.0), henav::Error);
}

TEST(Stats, MedianAndPercentile) {
  EXPECT_EQ(median({3, 1, 2}), 2.0);
  EXPECT_EQ(median({4, 1, 3, 2}), 2.5);
  EXPECT_EQ(median({7}), 7.0);
  EXPECT_EQ(median({5, kNaN, 1}), 3.0);  // NaN ignored
  EXPECT_TRUE(std::isnan(median({})));
  EXPECT_TRUE(std::isnan(median({kNaN})));
  // Type 7: rank p (n - 1), linear between neighbours.
  EXPECT_DOUBLE_EQ(percentile({5, 1, 4, 2, 3}, 0.95), 4.8);
  EXPECT_DOUBLE_EQ(percentile({5, 1, 4, 2, 3}, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(percentile({5, 1, 4, 2, 3}, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(percentile({5, 1, 4, 2, 3}, 1.0), 5.0);
  EXPECT_DOUBLE_EQ(percentile({10, 20}, 0.25), 12.5);
  EXPECT_DOUBLE_EQ(percentile({10}, 0.95), 10.0);
  EXPECT_TRUE(std::isnan(percentile({}, 0.5)));
  EXPECT_THROW(percentile({1.0}, 1.5), henav::Error);
}

// ---- summaries ----------------------------------------------------------------------------------

namespace {
std::vector<TrialResult> sample_campaign() {
  std::vector<TrialResult> rs;
  // corridor/henav listed first in the file, but rows are ordered room before corridor.
  TrialResult t = trial("corridor", "henav", false, 60, 9999, 0);
  t.timed_out = true;
  rs.push_back(t);
  // room/ag: 3 successes, 1 collision.
  rs.push_back(trial("room", "ag", true, 10, 4000, 4, 1.0, 2.0));
  rs.push_back(trial("room", "ag", true, 12, 5000, 5, 2.0, 4.0));
  rs.push_back(trial("room", "ag", true, 14, 9000, 6, 3.0, 6.0));
  t = trial("room", "ag", false, 3, 100, 2, 10.0, 20.0);
  t.collided = true;
  rs.push_back(t);
  // room/henav: one success, one error, one plain failure; one trial without replans.
  rs.push_back(trial("room", "henav", true, 11, 3000, 0, 99.0, 99.0));
  t = trial("room", "henav", false, 0, 0, 3, 1.5, 1.5);
  t.message = "error: boom";
  rs.push_back(t);
  t = trial("room", "henav", false, 0, 0, 3, 2.5, 3.5);
  t.message = "planner gave up";
  rs.push_back(t);
  // room/esdf with ESDF time.
  t = trial("room", "esdf", true, 15, 8000, 3, 6.0, 9.0);
  t.esdf_ms_median = 4.0;
  rs.push_back(t);
  return rs;
}
}  // namespace

TEST(Report, SummaryByWorldAndMethod) {
  const auto rows = summarize(sample_campaign());
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].world, "room");
  EXPECT_EQ(rows[0].method, "henav");
  EXPECT_EQ(rows[1].method, "ag");
  EXPECT_EQ(rows[2].method, "esdf");
  EXPECT_EQ(rows[3].world, "corridor");

  const SummaryRow& ag = rows[1];
  EXPECT_EQ(ag.n, 4u);
  EXPECT_EQ(ag.successes, 3u);
  EXPECT_EQ(ag.collisions, 1u);
  EXPECT_EQ(ag.timeouts, 0u);
  EXPECT_DOUBLE_EQ(ag.success_rate, 0.75);
  EXPECT_NEAR(ag.success_ci.lo, 0.300641842582, 1e-11);
  EXPECT_NEAR(ag.success_ci.hi, 0.954412739190, 1e-11);
  EXPECT_DOUBLE_EQ(ag.move_time_s, 12.0);    // (10 + 12 + 14) / 3: the collision is left out
  EXPECT_DOUBLE_EQ(ag.energy_j, 6000.0);     // (4000 + 5000 + 9000) / 3
  EXPECT_DOUBLE_EQ(ag.fly_time_s, 3.0);      // (2.5 + 3 + 3.5) / 3
  EXPECT_DOUBLE_EQ(ag.drive_time_s, 9.0);
  EXPECT_DOUBLE_EQ(ag.plan_ms_median, 2.5);  // median of {1, 2, 3, 10}: every trial with replans
  EXPECT_DOUBLE_EQ(ag.plan_ms_p95, 5.0);     // median of {2, 4, 6, 20}
  EXPECT_TRUE(std::isnan(ag.esdf_ms_median));

  const SummaryRow& he = rows[0];
  EXPECT_EQ(he.n, 3u);
  EXPECT_EQ(he.successes, 1u);
  EXPECT_EQ(he.other_failures, 2u);
  EXPECT_EQ(he.errors, 1u);
  EXPECT_DOUBLE_EQ(he.move_time_s, 11.0);
  EXPECT_DOUBLE_EQ(he.plan_ms_median, 2.0);  // {1.5, 2.5}: the trial without replans does not count
  EXPECT_DOUBLE_EQ(he.plan_ms_p95, 2.5);     // {1.5, 3.5}

  EXPECT_DOUBLE_EQ(rows[2].esdf_ms_median, 4.0);

  const SummaryRow& corr = rows[3];
  EXPECT_EQ(corr.timeouts, 1u);
  EXPECT_EQ(corr.successes, 0u);
  EXPECT_TRUE(std::isnan(corr.move_time_s));
  EXPECT_TRUE(std::isnan(corr.energy_j));
  EXPECT_TRUE(std::isnan(corr.plan_ms_median));
  EXPECT_EQ(corr.success_ci.lo, 0.0);
  EXPECT_NEAR(corr.success_ci.hi, 0.793450685623, 1e-11);
  EXPECT_TRUE(summarize({}).empty());
}

TEST(Report, TextTable) {
  const std::string t = format_table(summarize(sample_campaign()));
  EXPECT_EQ(t.find("room, camera sensing\n"), 0u) << t;
  EXPECT_NE(t.find("corridor, camera sensing\n"), std::string::npos);
  EXPECT_LT(t.find("room, camera"), t.find("corridor, camera"));
  for (const char* h : {"method", "success", "95% CI", "move s", "fly s", "drive s", "energy J", "plan med ms",
                        "plan p95 ms", "esdf ms", "coll", "t/o"})
    EXPECT_NE(t.find(h), std::string::npos) << h;
  // The ag line, column by column.
  std::istringstream in(t);
  std::string line, ag_line, corridor_line;
  while (std::getline(in, line)) {
    if (line.rfind("ag ", 0) == 0) ag_line = line;
    if (line.rfind("henav ", 0) == 0 && !ag_line.empty()) corridor_line = line;
  }
  ASSERT_FALSE(ag_line.empty()) << t;
  std::istringstream cells(ag_line);
  std::vector<std::string> c;
  for (std::string w; cells >> w;) c.push_back(w);
  // method n success % [lo, hi] move fly drive energy plan plan esdf coll t/o other
  const std::vector<std::string> want = {"ag",    "4",     "75.0",   "%",      "[30.1,", "95.4]", "12.00", "3.00",
                                         "9.00",  "6000.0", "2.50",  "5.00",   "-",      "1",     "0",     "0"};
  EXPECT_EQ(c, want) << ag_line;
  ASSERT_FALSE(corridor_line.empty()) << t;
  EXPECT_NE(corridor_line.find("0.0 %"), std::string::npos) << corridor_line;
  EXPECT_NE(corridor_line.find("[0.0, 79.3]"), std::string::npos) << corridor_line;
  EXPECT_EQ(format_table({}), "no trials\n");
}

TEST(Report, Markdown) {
  const auto rows = summarize(sample_campaign());
  const std::string md = format_markdown(rows);
  std::istringstream in(md);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 2 + rows.size());
  const std::size_t bars = count(lines[0], "|");
  EXPECT_EQ(bars, 17u);
  for (const auto& l : lines) {
    EXPECT_EQ(l.front(), '|');
    EXPECT_EQ(l.back(), '|');
    EXPECT_EQ(count(l, "|"), bars) << l;
  }
  EXPECT_NE(lines[3].find("| room | camera | ag | 4 | 75.0 % | 30.1-95.4 % | 12.00 |"), std::string::npos) << lines[3];
}

TEST(Report, JsonlToTableEndToEnd) {
  // What `henav report` does: read records back, summarise; the same rows as from memory.
  std::stringstream ss;
  write_jsonl(ss, sample_campaign());
  const auto back = read_jsonl(ss, "mem");
  EXPECT_EQ(format_table(summarize(back)), format_table(summarize(sample_campaign())));
}

// ---- pictures -----------------------------------------------------------------------------------

namespace {
World small_world() {
  WorldSpec spec;
  spec.kind = WorldKind::Custom;
  spec.bounds.min = {-5, -3, 0};
  spec.bounds.max = {5, 3, 4};
  spec.obstacles.push_back(Primitive::box(SemanticClass::Wall, {0, 0, 0.75}, {0.2, 2.0, 0.75}));
  spec.obstacles.push_back(Primitive::cylinder(SemanticClass::Pillar, {2.5, 1.0, 1.0}, 0.4, 1.0));
  spec.start = {-4, 0, 0.1};
  spec.goal = {4, 0, 0.1};
  return World(spec);
}

// Drives to the wall, flies over it, lands, drives on, and hits the pillar.
TrialResult flown_trial() {
  TrialResult r;
  r.world = "custom";
  r.seed = 3;
  r.method = "henav";
  r.sensing = "truth";
  r.collided = true;
  r.move_time_s = 9.5;
  const henav::plan::Mode G = henav::plan::Mode::Ground, A = henav::plan::Mode::Aerial;
  const struct {
    double x, z;
    henav::plan::Mode m;
  } pts[] = {{-4, 0.1, G}, {-2, 0.1, G}, {-1, 0.1, G}, {-0.5, 1.0, A}, {0, 2.0, A},
             {0.5, 1.0, A}, {1.0, 0.1, G}, {1.5, 0.1, G}, {2.1, 0.1, G}};
  double t = 0;
  for (const auto& p : pts) {
    TrialSample s;
    s.t = t;
    t += 1;
    s.p = {p.x, 0.8, p.z};
    s.mode = p.m;
    r.path.push_back(s);
  }
  r.collision_point = Eigen::Vector3d(2.1, 0.8, 0.1);
  return r;
}
}  // namespace

TEST(TrialSvg, OverlaysFollowTheModes) {
  const TrialResult r = flown_trial();
  const TrialSvgOptions opt;
  const auto ov = trial_overlays(r, opt);
  // ground, aerial, ground runs; take-off; landing; collision.
  ASSERT_EQ(ov.size(), 6u);
  EXPECT_TRUE(ov[0].polyline);
  EXPECT_EQ(ov[0].points.size(), 3u);
  EXPECT_EQ(ov[0].label, "ground");
  EXPECT_EQ(ov[1].label, "aerial");
  EXPECT_EQ(ov[1].colour.r, opt.aerial_colour.r);
  EXPECT_EQ(ov[1].points.size(), 4u);  // shares the last ground sample
  EXPECT_EQ(ov[1].points.front(), ov[0].points.back());
  EXPECT_EQ(ov[2].label, "");          // second ground run: no second legend entry
  EXPECT_EQ(ov[2].colour.b, opt.ground_colour.b);
  EXPECT_EQ(ov[2].points.front(), ov[1].points.back());
  EXPECT_EQ(ov[3].label, "take-off");
  ASSERT_EQ(ov[3].points.size(), 1u);
  EXPECT_EQ(ov[3].points[0], Eigen::Vector3d(-1, 0.8, 0.1));
  EXPECT_FALSE(ov[3].polyline);
  EXPECT_EQ(ov[4].label, "landing");
  EXPECT_EQ(ov[4].points[0], Eigen::Vector3d(0.5, 0.8, 1.0));
  EXPECT_EQ(ov[5].label, "collision");
  EXPECT_EQ(ov[5].points[0], Eigen::Vector3d(2.1, 0.8, 0.1));

  // Without the explicit point the last sample marks the collision; no collision, no marker.
  TrialResult r2 = r;
  r2.collision_point.reset();
  EXPECT_EQ(trial_overlays(r2).back().points[0], r.path.back().p);
  r2.collided = false;
  EXPECT_EQ(trial_overlays(r2).back().label, "landing");
  EXPECT_TRUE(trial_overlays(TrialResult{}).empty());
}

TEST(TrialSvg, PictureIsWellFormed) {
  const World w = small_world();
  const TrialResult r = flown_trial();
  const std::string file = ::testing::TempDir() + "henav_trial.svg";
  write_trial_svg(w, r, file);
  std::ifstream f(file);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string svg = ss.str();
  EXPECT_EQ(svg, trial_svg(w, r));
  ASSERT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_EQ(xml_problem(svg), "");
  EXPECT_EQ(count(svg, "class=\"obstacle\""), 2 * w.obstacles().size());
  // 3 polylines and 3 markers, each in both views.
  EXPECT_EQ(count(svg, "<polyline class=\"overlay\""), 6u);
  EXPECT_EQ(count(svg, "<circle class=\"overlay\""), 6u);
  for (const char* label : {">ground<", ">aerial<", ">take-off<", ">landing<", ">collision<", ">start<", ">goal<",
                            ">wall<", ">pillar<", "top view", "side view"})
    EXPECT_NE(svg.find(label), std::string::npos) << label;
  EXPECT_NE(svg.find("custom seed 3, henav, truth: collision after 9.5 s"), std::string::npos);
  EXPECT_EQ(trial_svg_filename(r), "custom-3-henav-truth.svg");
  EXPECT_THROW(write_trial_svg(w, r, "/nonexistent/dir/x.svg"), henav::Error);

  TrialResult ok = r;
  ok.collided = false;
  ok.success = true;
  ok.energy_j = 4321;
  const std::string svg2 = trial_svg(w, ok);
  EXPECT_EQ(xml_problem(svg2), "");
  EXPECT_EQ(count(svg2, ">collision<"), 0u);
  EXPECT_NE(svg2.find("success in 9.5 s, 4321 J"), std::string::npos);
  // A message with markup is escaped.
  TrialResult odd;
  odd.message = "a <b> & \"c\"";
  EXPECT_EQ(xml_problem(trial_svg(w, odd)), "");
}

TEST(CampaignSvg, BarsAndIntervals) {
  const auto rows = summarize(sample_campaign());
  const std::string svg = campaign_svg(rows, "test <campaign>");
  EXPECT_EQ(xml_problem(svg), "");
  EXPECT_EQ(count(svg, "class=\"bar success\""), rows.size());
  EXPECT_EQ(count(svg, "class=\"bar energy\""), rows.size());
  EXPECT_EQ(count(svg, "class=\"ci\""), rows.size());
  EXPECT_EQ(count(svg, "class=\"panel\""), 2u);  // room, corridor
  EXPECT_EQ(count(svg, "class=\"legend\""), 3u);  // henav, ag, esdf
  EXPECT_NE(svg.find("&lt;campaign&gt;"), std::string::npos);
  // 75 % of the 180 px chart; energy axis up to 10000 J (the next 1-2-5 step above 8000), so the
  // ag mean of 6000 J is 108 px; corridor/henav has no successful trial: a zero-height bar.
  EXPECT_NE(svg.find("data-method=\"ag\" x=\"") , std::string::npos);
  EXPECT_NE(svg.find("height=\"135.00\""), std::string::npos);
  EXPECT_NE(svg.find("height=\"108.00\""), std::string::npos);
  EXPECT_NE(svg.find("no successful trial"), std::string::npos);
  EXPECT_NE(svg.find(">10000<"), std::string::npos);
  EXPECT_EQ(xml_problem(campaign_svg({})), "");
  EXPECT_THROW(write_campaign_svg(rows, "/nonexistent/dir/x.svg"), henav::Error);
}
