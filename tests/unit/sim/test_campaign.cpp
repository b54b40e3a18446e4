#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>

#include "henav/core/error.hpp"
#include "henav/sim/campaign.hpp"

using namespace henav::sim;
using henav::Error;
using henav::ErrorCode;

namespace {

// Runs `f`, expects a henav::Error with `code` whose what() contains `needle`.
template <typename F>
void expect_error(F&& f, ErrorCode code, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one containing: " << needle;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << "what(): " << e.what() << "\nwanted: " << needle;
  }
}

CampaignSpec small_campaign() {
  CampaignSpec c;
  c.worlds = {WorldKind::Room, WorldKind::Corridor};
  c.seeds = {1, 2, 3};
  c.methods = {Method::Ag, Method::Ego};
  c.sensings = {Sensing::Camera};
  c.base.timeout_s = 12.5;
  c.base.record_path = false;
  return c;
}

// A deterministic fake trial: outcome and numbers derived from the seed and method only.
TrialResult fake_trial(const TrialSpec& s) {
  TrialResult r;
  r.success = s.seed % 3 != 0;
  r.collided = !r.success;
  r.move_time_s = 10.0 + static_cast<double>(s.seed) * 0.5 + static_cast<double>(s.method);
  r.energy_j = 1000.0 * static_cast<double>(s.seed);
  r.replans = static_cast<int>(s.seed);
  r.path.push_back(TrialSample{});
  return r;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

// ---- seed lists and shards ----------------------------------------------------------------------

TEST(SeedList, RangesAndLists) {
  EXPECT_EQ(parse_seed_list("1-5"), (std::vector<std::uint64_t>{1, 2, 3, 4, 5}));
  EXPECT_EQ(parse_seed_list("7"), (std::vector<std::uint64_t>{7}));
  EXPECT_EQ(parse_seed_list("1,3,10-12"), (std::vector<std::uint64_t>{1, 3, 10, 11, 12}));
  EXPECT_EQ(parse_seed_list(" 4 , 2 "), (std::vector<std::uint64_t>{4, 2}));
  EXPECT_EQ(parse_seed_list("0-0"), (std::vector<std::uint64_t>{0}));
  EXPECT_EQ(parse_seed_list("1-100").size(), 100u);
  EXPECT_EQ(parse_seed_list("18446744073709551615"), (std::vector<std::uint64_t>{18446744073709551615ull}));
  EXPECT_EQ(parse_seed_list("18446744073709551614-18446744073709551615").size(), 2u);
}

TEST(SeedList, BadInputNamesTheProblem) {
  expect_error([] { parse_seed_list(""); }, ErrorCode::InvalidArgument, "empty");
  expect_error([] { parse_seed_list("5-3"); }, ErrorCode::InvalidArgument, "runs backwards");
  expect_error([] { parse_seed_list("abc"); }, ErrorCode::InvalidArgument, "\"abc\" is not a seed");
  expect_error([] { parse_seed_list("1,,2"); }, ErrorCode::InvalidArgument, "empty item");
  expect_error([] { parse_seed_list("1,"); }, ErrorCode::InvalidArgument, "empty item");
  expect_error([] { parse_seed_list("1-"); }, ErrorCode::InvalidArgument, "not a range");
  expect_error([] { parse_seed_list("-3"); }, ErrorCode::InvalidArgument, "not a range");
  expect_error([] { parse_seed_list("1.5"); }, ErrorCode::InvalidArgument, "not a seed");
  expect_error([] { parse_seed_list("1-3,2"); }, ErrorCode::InvalidArgument, "seed 2 appears twice");
  expect_error([] { parse_seed_list("18446744073709551616"); }, ErrorCode::InvalidArgument, "not a seed");
  expect_error([] { parse_seed_list("0-2000000"); }, ErrorCode::InvalidArgument, "more than 1000000 seeds");
}

TEST(Shard, Parse) {
  const Shard s = parse_shard("2/8");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 8);
  EXPECT_EQ(parse_shard("1/1").count, 1);
  expect_error([] { parse_shard("0/3"); }, ErrorCode::InvalidArgument, "numbered from 1");
  expect_error([] { parse_shard("4/3"); }, ErrorCode::InvalidArgument, "k must be in 1..3");
  expect_error([] { parse_shard("1/0"); }, ErrorCode::InvalidArgument, "n must be >= 1");
  expect_error([] { parse_shard("3"); }, ErrorCode::InvalidArgument, "expected k/n");
  expect_error([] { parse_shard("a/b"); }, ErrorCode::InvalidArgument, "two whole numbers");
  expect_error([] { parse_shard("-1/3"); }, ErrorCode::InvalidArgument, "two whole numbers");
  EXPECT_FALSE((Shard{0, 3}.validate()));
  EXPECT_FALSE((Shard{1, 0}.validate()));
  EXPECT_TRUE((Shard{3, 3}.validate()));
}

// ---- expansion ----------------------------------------------------------------------------------

TEST(Campaign, ExpandsInFixedOrder) {
  const CampaignSpec c = small_campaign();
  const std::vector<TrialSpec> specs = expand_campaign(c);
  ASSERT_EQ(specs.size(), 12u);
  ASSERT_EQ(c.size(), 12u);
  // world (outer) > sensing > method > seed (inner)
  const WorldKind worlds[] = {WorldKind::Room, WorldKind::Corridor};
  const Method methods[] = {Method::Ag, Method::Ego};
  std::size_t i = 0;
  for (WorldKind w : worlds)
    for (Method m : methods)
      for (std::uint64_t seed : {1u, 2u, 3u}) {
        EXPECT_EQ(specs[i].world, w) << i;
        EXPECT_EQ(specs[i].method, m) << i;
        EXPECT_EQ(specs[i].seed, seed) << i;
        EXPECT_EQ(specs[i].sensing, Sensing::Camera) << i;
        EXPECT_DOUBLE_EQ(specs[i].timeout_s, 12.5);  // the base is copied into every spec
        EXPECT_FALSE(specs[i].record_path);
        ++i;
      }
  CampaignSpec two = c;
  two.sensings = {Sensing::Truth, Sensing::Camera};
  const auto s2 = expand_campaign(two);
  ASSERT_EQ(s2.size(), 24u);
  EXPECT_EQ(s2[0].sensing, Sensing::Truth);
  EXPECT_EQ(s2[6].sensing, Sensing::Camera);
  EXPECT_EQ(s2[6].world, WorldKind::Room);
  EXPECT_EQ(s2[12].world, WorldKind::Corridor);
}

TEST(Campaign, ValidateRejectsBadSpecs) {
  CampaignSpec c = small_campaign();
  c.seeds.clear();
  EXPECT_FALSE(c.validate());
  expect_error([&] { expand_campaign(c); }, ErrorCode::InvalidArgument, "seeds: empty");
  c = small_campaign();
  c.methods = {Method::Ag, Method::Ag};
  expect_error([&] { expand_campaign(c); }, ErrorCode::InvalidArgument, "duplicate method");
  c = small_campaign();
  c.worlds = {WorldKind::Custom};
  expect_error([&] { expand_campaign(c); }, ErrorCode::InvalidArgument, "custom");
  c = small_campaign();
  c.sensings.clear();
  EXPECT_FALSE(c.validate());
}

TEST(Campaign, ShardsPartitionTheSpecs) {
  const std::vector<TrialSpec> specs = expand_campaign(small_campaign());
  for (int n = 1; n <= 14; ++n) {
    std::multiset<std::tuple<int, std::uint64_t, int>> seen;
    std::size_t total = 0;
    for (int k = 1; k <= n; ++k) {
      const auto part = select_shard(specs, Shard{k, n});
      // Shard k holds indices k-1, k-1+n, ...: sizes differ by at most one.
      const std::size_t expected = specs.size() / n + (static_cast<std::size_t>(k - 1) < specs.size() % n ? 1 : 0);
      EXPECT_EQ(part.size(), expected) << k << "/" << n;
      for (std::size_t j = 0; j < part.size(); ++j) {
        const TrialSpec& want = specs[static_cast<std::size_t>(k - 1) + j * static_cast<std::size_t>(n)];
        EXPECT_EQ(part[j].seed, want.seed);
        EXPECT_EQ(part[j].method, want.method);
        EXPECT_EQ(part[j].world, want.world);
        seen.insert({static_cast<int>(part[j].world), part[j].seed, static_cast<int>(part[j].method)});
      }
      total += part.size();
    }
    EXPECT_EQ(total, specs.size());
    using Id = std::tuple<int, std::uint64_t, int>;
    EXPECT_EQ(std::set<Id>(seen.begin(), seen.end()).size(), specs.size());
  }
  // 12 specs in 5 shards: 3, 3, 2, 2, 2.
  EXPECT_EQ(select_shard(specs, {1, 5}).size(), 3u);
  EXPECT_EQ(select_shard(specs, {3, 5}).size(), 2u);
  EXPECT_EQ(select_shard(specs, {2, 5})[1].seed, specs[6].seed);
  EXPECT_THROW(select_shard(specs, {0, 5}), Error);
}

// ---- running ------------------------------------------------------------------------------------

TEST(Campaign, ResultsComeBackInSpecOrder) {
  std::vector<TrialSpec> specs;
  for (std::uint64_t s = 1; s <= 24; ++s) {
    TrialSpec t;
    t.seed = s;
    t.method = s % 2 ? Method::Ag : Method::Esdf;
    specs.push_back(t);
  }
  CampaignOptions opt;
  opt.jobs = 4;
  std::atomic<int> in_callback{0};
  std::atomic<bool> overlapped{false};
  std::vector<std::size_t> done_seen, sink_seen;
  std::vector<std::uint64_t> finish_order;
  // Spec 0 does not finish before some later spec's finish has been reported, so finishing order
  // differs from spec order however the threads are scheduled (waiting only for another runner
  // to return was not enough: under load spec 0's report could still come first); the others
  // take longer the earlier they are.
  std::atomic<int> reported{0};
  opt.runner = [&reported](const TrialSpec& s) {
    if (s.seed == 1) {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (reported.load() == 0 && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(25 - static_cast<int>(s.seed)));
    }
    return fake_trial(s);
  };
  opt.progress = [&](std::size_t done, std::size_t total, const TrialResult& last) {
    ++reported;
    if (in_callback.fetch_add(1) != 0) overlapped = true;
    EXPECT_EQ(total, 24u);
    done_seen.push_back(done);
    finish_order.push_back(last.seed);
    in_callback.fetch_sub(1);
  };
  opt.sink = [&](std::size_t index, const TrialResult& r) {
    if (in_callback.fetch_add(1) != 0) overlapped = true;
    EXPECT_EQ(r.seed, specs[index].seed);
    sink_seen.push_back(index);
    in_callback.fetch_sub(1);
  };
  const auto results = run_campaign(specs, opt);
  ASSERT_EQ(results.size(), specs.size());
  EXPECT_FALSE(overlapped);
  for (std::size_t i = 0; i < specs.size(); ++i) {
    EXPECT_EQ(results[i].seed, specs[i].seed);
    EXPECT_EQ(results[i].method, std::string(to_string(specs[i].method)));
    EXPECT_EQ(results[i].world, "room");
    EXPECT_EQ(results[i].sensing, "camera");
    EXPECT_DOUBLE_EQ(results[i].energy_j, 1000.0 * static_cast<double>(specs[i].seed));
    EXPECT_EQ(results[i].path.size(), 1u);  // keep_paths defaults to true
    EXPECT_EQ(done_seen[i], i + 1);
    EXPECT_EQ(sink_seen[i], i);
  }
  EXPECT_NE(finish_order.front(), 1u);
  EXPECT_NE(finish_order, (std::vector<std::uint64_t>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17,
                                                      18, 19, 20, 21, 22, 23, 24}));
}

TEST(Campaign, SameResultsOnOneOrManyThreads) {
  const auto specs = expand_campaign(small_campaign());
  CampaignOptions one, many;
  one.jobs = 1;
  many.jobs = 7;
  one.runner = many.runner = fake_trial;
  const auto a = run_campaign(specs, one), b = run_campaign(specs, many);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(to_json(a[i]), to_json(b[i]));
  CampaignOptions dflt;  // jobs = 0: hardware concurrency
  dflt.runner = fake_trial;
  const auto c = run_campaign(specs, dflt);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(to_json(a[i]), to_json(c[i]));
  EXPECT_TRUE(run_campaign({}, dflt).empty());
}

TEST(Campaign, AThrowingTrialBecomesAFailedResult) {
  const auto specs = expand_campaign(small_campaign());
  CampaignOptions opt;
  opt.jobs = 3;
  opt.runner = [](const TrialSpec& s) -> TrialResult {
    if (s.seed == 2 && s.method == Method::Ego) throw std::runtime_error("planner exploded");
    if (s.seed == 3 && s.method == Method::Ego) throw 42;
    TrialResult r = fake_trial(s);
    r.world = "wrong";  // the campaign sets identity fields from the spec
    r.seed = 999;
    return r;
  };
  const auto results = run_campaign(specs, opt);
  ASSERT_EQ(results.size(), 12u);
  int errors = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const TrialResult& r = results[i];
    EXPECT_EQ(r.seed, specs[i].seed);
    EXPECT_EQ(r.world, std::string(to_string(specs[i].world)));
    if (specs[i].method == Method::Ego && specs[i].seed >= 2) {
      ++errors;
      EXPECT_FALSE(r.success);
      EXPECT_FALSE(r.collided);
      EXPECT_FALSE(r.timed_out);
      EXPECT_TRUE(is_error_result(r));
      EXPECT_EQ(r.message, specs[i].seed == 2 ? "error: planner exploded" : "error: unknown exception");
    } else {
      EXPECT_FALSE(is_error_result(r));
      EXPECT_DOUBLE_EQ(r.energy_j, 1000.0 * static_cast<double>(specs[i].seed));
    }
  }
  EXPECT_EQ(errors, 4);  // two worlds x seeds 2, 3
}

TEST(Campaign, DropsPathsWhenAsked) {
  const auto specs = expand_campaign(small_campaign());
  CampaignOptions opt;
  opt.runner = fake_trial;
  opt.keep_paths = false;
  std::size_t sink_paths = 0;
  opt.sink = [&](std::size_t, const TrialResult& r) { sink_paths += r.path.size(); };
  const auto results = run_campaign(specs, opt);
  EXPECT_EQ(sink_paths, specs.size());  // the sink still sees them
  for (const auto& r : results) EXPECT_TRUE(r.path.empty());
}

TEST(Campaign, CallbackExceptionsPropagate) {
  const auto specs = expand_campaign(small_campaign());
  CampaignOptions opt;
  opt.jobs = 2;
  opt.runner = fake_trial;
  std::atomic<int> calls{0};
  opt.sink = [&](std::size_t index, const TrialResult&) {
    ++calls;
    if (index == 3) throw std::runtime_error("disk full");
  };
  EXPECT_THROW(run_campaign(specs, opt), std::runtime_error);
  EXPECT_EQ(calls.load(), 4);  // no sink call after the failing one
}

// ---- JSON ---------------------------------------------------------------------------------------

namespace {
TrialResult sample_result() {
  TrialResult r;
  r.world = "room";
  r.seed = 7;
  r.method = "henav";
  r.sensing = "camera";
  r.success = true;
  r.move_time_s = 12.25;
  r.fly_time_s = 5.5;
  r.drive_time_s = 6.75;
  r.energy_j = 7447.4;
  r.mode_switches = 2;
  r.replans = 31;
  r.plan_ms_median = 0.7;
  r.plan_ms_p95 = 1.5;
  r.map_ms_median = 3;
  r.path_length_m = 17.125;
  r.message = "reached the goal";
  return r;
}
}  // namespace

TEST(Jsonl, ExactFieldNamesAndOrder) {
  EXPECT_EQ(to_json(sample_result()),
            "{\"world\":\"room\",\"seed\":7,\"method\":\"henav\",\"sensing\":\"camera\",\"success\":true,"
            "\"collided\":false,\"timed_out\":false,\"move_time_s\":12.25,\"fly_time_s\":5.5,\"drive_time_s\":6.75,"
            "\"energy_j\":7447.4,\"mode_switches\":2,\"replans\":31,\"plan_ms_median\":0.7,\"plan_ms_p95\":1.5,"
            "\"esdf_ms_median\":0,\"map_ms_median\":3,\"ssc_ms_median\":0,\"path_length_m\":17.125,"
            "\"message\":\"reached the goal\"}");
}

TEST(Jsonl, RoundTripIsExact) {
  const double values[] = {0.1,
                           1.0 / 3.0,
                           3.141592653589793,
                           1e-300,
                           5e-324,  // smallest denormal
                           1.7976931348623157e308,
                           -0.0,
                           -2.5e-7,
                           123456789.12345679,
                           0.30000000000000004};
  for (double v : values) {
    TrialResult r = sample_result();
    r.move_time_s = v;
    r.energy_j = -v;
    r.esdf_ms_median = v * 0.5;
    const TrialResult back = parse_trial_json(to_json(r));
    EXPECT_TRUE(same_bits(back.move_time_s, r.move_time_s)) << to_json(r);
    EXPECT_TRUE(same_bits(back.energy_j, r.energy_j)) << to_json(r);
    EXPECT_TRUE(same_bits(back.esdf_ms_median, r.esdf_ms_median)) << to_json(r);
  }
  TrialResult r = sample_result();
  r.seed = std::numeric_limits<std::uint64_t>::max();
  r.mode_switches = std::numeric_limits<int>::min();
  r.replans = std::numeric_limits<int>::max();
  r.message = "quote \" backslash \\ newline \n tab \t ctrl \x01 del \x7f utf-8 \xc3\xa9 / slash";
  r.world = "";
  r.collided = true;
  r.timed_out = true;
  r.plan_ms_p95 = std::numeric_limits<double>::quiet_NaN();  // written as null
  const std::string line = to_json(r);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_NE(line.find("\"plan_ms_p95\":null"), std::string::npos);
  EXPECT_NE(line.find("\\u0001"), std::string::npos);
  const TrialResult back = parse_trial_json(line);
  EXPECT_EQ(back.seed, r.seed);
  EXPECT_EQ(back.mode_switches, r.mode_switches);
  EXPECT_EQ(back.replans, r.replans);
  EXPECT_EQ(back.message, r.message);
  EXPECT_EQ(back.world, "");
  EXPECT_TRUE(back.collided);
  EXPECT_TRUE(back.timed_out);
  EXPECT_TRUE(std::isnan(back.plan_ms_p95));
  EXPECT_EQ(to_json(back), line);
}

TEST(Jsonl, ReadsOtherValidJson) {
  // Whitespace, \u escapes (with a surrogate pair), exponents and a different key order are fine.
  std::string line = to_json(sample_result());
  // Move "message" to the front, add spaces.
  const std::size_t m = line.find(",\"message\"");
  std::string text = "  { \"message\" : \"caf\\u00e9 \\ud83d\\ude00 \\/\" , " + line.substr(1, m - 1) + " }  ";
  text.replace(text.find("\"energy_j\":7447.4"), 17, "\"energy_j\" : 7.4474E+3");
  const TrialResult r = parse_trial_json(text);
  EXPECT_EQ(r.message, "caf\xc3\xa9 \xf0\x9f\x98\x80 /");
  EXPECT_DOUBLE_EQ(r.energy_j, 7447.4);
  EXPECT_EQ(r.seed, 7u);
}

TEST(Jsonl, MalformedInputIsRejectedWithAReason) {
  const std::string good = to_json(sample_result());
  auto replaced = [&](const std::string& what, const std::string& with) {
    std::string s = good;
    const std::size_t p = s.find(what);
    EXPECT_NE(p, std::string::npos) << what;
    return s.replace(p, what.size(), with);
  };
  struct Case {
    std::string text;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {"", "column 1: expected '{'"},
      {"[1,2]", "expected '{'"},
      {"{}", "empty object"},
      {good.substr(0, good.size() - 1), "expected ',' or '}' after the value of \"message\", found the end"},
      {good + "x", "unexpected text after the object, found 'x'"},
      {good + "{}", "unexpected text after the object"},
      {replaced("\"world\"", "\"planet\""), "unknown key \"planet\""},
      {replaced("\"method\":\"henav\",", ""), "missing field(s): method"},
      {replaced("\"method\":\"henav\"", "\"method\":\"henav\",\"seed\":8"), "duplicate key \"seed\""},
      {replaced("\"seed\":7", "\"seed\":\"7\""), "\"seed\" must be a whole number >= 0"},
      {replaced("\"seed\":7", "\"seed\":7.5"), "\"seed\" must be a whole number in 0.."},
      {replaced("\"seed\":7", "\"seed\":-7"), "\"seed\" must be a whole number in 0.."},
      {replaced("\"seed\":7", "\"seed\":1e3"), "\"seed\" must be a whole number in 0.."},
      {replaced("\"seed\":7", "\"seed\":18446744073709551616"), "\"seed\" must be a whole number in 0.."},
      {replaced("\"replans\":31", "\"replans\":3000000000"), "\"replans\" must be a whole number in the int range"},
      {replaced("\"replans\":31", "\"replans\":031"), "leading zeros"},
      {replaced("\"success\":true", "\"success\":True"), "\"success\" must be true or false"},
      {replaced("\"success\":true", "\"success\":1"), "\"success\" must be true or false"},
      {replaced("\"world\":\"room\"", "\"world\":null"), "\"world\" must be a string"},
      {replaced("\"energy_j\":7447.4", "\"energy_j\":NaN"), "\"energy_j\" must be a number or null"},
      {replaced("\"energy_j\":7447.4", "\"energy_j\":1e400"), "number out of range"},
      {replaced("\"energy_j\":7447.4", "\"energy_j\":.5"), "must be a number or null"},
      {replaced("\"energy_j\":7447.4", "\"energy_j\":5."), "expected a digit after '.'"},
      {replaced("\"energy_j\":7447.4", "\"energy_j\":5e"), "expected a digit in the exponent"},
      {replaced("\"energy_j\":7447.4", "\"energy_j\":+5"), "must be a number or null"},
      {replaced("\"energy_j\":7447.4", "\"energy_j\":[1]"), "must be a number or null"},
      {replaced("\"seed\":7", "\"seed\" 7"), "expected ':' after key \"seed\""},
      {replaced("\"seed\":7,", "\"seed\":7,,"), "expected a string"},
      {replaced("\"seed\":7,", "\"seed\":7 \"method\""), "expected ',' or '}' after the value of \"seed\""},
      {replaced("{\"world\"", "{'world'"), "expected a string, found '''"},
      {replaced("reached the goal", "bad \\x escape"), "bad escape \\x"},
      {replaced("reached the goal", "tab\there"), "raw control character"},
      {replaced("reached the goal", "\\u12G4"), "bad hex digit"},
      {replaced("reached the goal", "\\ud800 alone"), "unpaired surrogate"},
      {replaced("reached the goal", "\\udc00"), "unpaired surrogate"},
      {replaced("\"reached the goal\"}", "\"reached the goal}"), "unterminated string"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    expect_error([&] { parse_trial_json(c.text); }, ErrorCode::ParseError, c.needle);
  }
  // The column points at the problem: the 'x' after the object.
  expect_error([&] { parse_trial_json(good + "x"); }, ErrorCode::ParseError,
               "column " + std::to_string(good.size() + 1) + ":");
}

TEST(Jsonl, StreamsNameTheLine) {
  std::vector<TrialResult> rs = {sample_result(), sample_result(), sample_result()};
  rs[1].seed = 8;
  rs[2].method = "ego";
  std::stringstream ss;
  write_jsonl(ss, rs);
  const std::string text = ss.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 3);
  std::stringstream in(text + "\n   \n");  // blank lines are skipped
  const auto back = read_jsonl(in, "x.jsonl");
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[1].seed, 8u);
  EXPECT_EQ(back[2].method, "ego");

  std::stringstream bad(to_json(rs[0]) + "\n\n{\"world\":\"room\"}\n");
  try {
    read_jsonl(bad, "trials.jsonl");
    ADD_FAILURE() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::ParseError);
    EXPECT_EQ(e.context(), "trials.jsonl:3");
    EXPECT_NE(std::string(e.what()).find("trials.jsonl:3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("missing field(s): seed, method"), std::string::npos) << e.what();
  }
}

TEST(Jsonl, Files) {
  const std::string path = ::testing::TempDir() + "henav_trials.jsonl";
  std::vector<TrialResult> rs = {sample_result()};
  write_jsonl_file(path, rs);
  const auto back = read_jsonl_file(path);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(to_json(back[0]), to_json(rs[0]));
  expect_error([] { read_jsonl_file("/nonexistent/dir/trials.jsonl"); }, ErrorCode::IoError, "cannot open");
  expect_error([&] { write_jsonl_file("/nonexistent/dir/trials.jsonl", rs); }, ErrorCode::IoError, "cannot open");
}

TEST(PlanTrace, OneFlatObjectPerPlanCall) {
  TrialPlanEvent e;
  e.t = 1.25;
  henav::plan::PlanAttempt& a = e.attempt;
  a.stage = 2;
  a.start.p = Eigen::Vector3d(-14, 0.5, 0.1);
  a.start.v = Eigen::Vector3d(3, 4, 0);
  a.start.mode = henav::plan::Mode::Ground;
  a.target.p = Eigen::Vector3d(-6.5, 0, 0.1);
  a.status = henav::plan::PlanStatus::ApproximateSuccess;
  a.adopted = true;
  a.duration = 6;
  a.fly_time = 1.5;
  a.end = Eigen::Vector3d(-7.75, -0.25, 0.1);
  a.extent = {Eigen::Vector3d(-14, -0.25, 0.1), Eigen::Vector3d(-7.75, 0.5, 1.25)};
  a.message = "fit \"front end\"";
  a.timings.total_ms = 4.5;
  a.timings.front_end_ms = 2.25;
  a.timings.optimize_ms = 1.5;
  a.timings.refine_ms = 0.25;
  a.expansions = 321;
  EXPECT_EQ(to_json(e),
            "{\"t\":1.25,\"stage\":2,\"start_x\":-14,\"start_y\":0.5,\"start_z\":0.1,\"start_speed\":5,"
            "\"start_mode\":\"Ground\",\"target_x\":-6.5,\"target_y\":0,\"target_z\":0.1,"
            "\"status\":\"ApproximateSuccess\",\"adopted\":true,\"duration_s\":6,\"fly_time_s\":1.5,"
            "\"end_x\":-7.75,\"end_y\":-0.25,\"end_z\":0.1,\"min_x\":-14,\"min_y\":-0.25,\"min_z\":0.1,"
            "\"max_x\":-7.75,\"max_y\":0.5,\"max_z\":1.25,\"total_ms\":4.5,\"front_end_ms\":2.25,"
            "\"optimize_ms\":1.5,\"refine_ms\":0.25,\"map_prep_ms\":0,\"expansions\":321,"
            "\"message\":\"fit \\\"front end\\\"\"}");
  TrialResult r;
  r.world = "corridor";
  r.seed = 75;
  r.method = "ag";
  r.sensing = "camera";
  EXPECT_EQ(trial_trace_filename(r), "corridor-75-ag-camera.plans.jsonl");
}
