#include "henav/sim/campaign.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <istream>
#include <limits>
#include <mutex>
#include <optional>
#include <ostream>
#include <set>
#include <thread>
#include <unordered_set>

#include "henav/core/error.hpp"

namespace henav::sim {

// ---- campaign spec, expansion, shards, seeds ----------------------------------------------------

namespace {

template <typename T>
bool has_duplicates(const std::vector<T>& v) {
  std::set<T> seen(v.begin(), v.end());
  return seen.size() != v.size();
}

std::string trim(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t')) --b;
  return std::string(s.substr(a, b - a));
}

// A non-negative decimal integer with nothing else around it.
std::optional<std::uint64_t> parse_u64(std::string_view s) {
  if (s.empty() || s.size() > 20) return std::nullopt;
  for (char c : s)
    if (c < '0' || c > '9') return std::nullopt;
  std::uint64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

}  // namespace

Status CampaignSpec::validate() const {
  if (worlds.empty()) return Status::failure("CampaignSpec.worlds: empty");
  if (seeds.empty()) return Status::failure("CampaignSpec.seeds: empty");
  if (methods.empty()) return Status::failure("CampaignSpec.methods: empty");
  if (sensings.empty()) return Status::failure("CampaignSpec.sensings: empty");
  if (has_duplicates(worlds)) return Status::failure("CampaignSpec.worlds: duplicate world");
  if (has_duplicates(seeds)) return Status::failure("CampaignSpec.seeds: duplicate seed");
  if (has_duplicates(methods)) return Status::failure("CampaignSpec.methods: duplicate method");
  if (has_duplicates(sensings)) return Status::failure("CampaignSpec.sensings: duplicate sensing mode");
  for (WorldKind w : worlds)
    if (w == WorldKind::Custom) return Status::failure("CampaignSpec.worlds: a campaign needs generated worlds, not custom");
  if (Status s = base.validate(); !s) return Status::failure("CampaignSpec.base: " + s.message());
  return Status::ok();
}

std::vector<TrialSpec> expand_campaign(const CampaignSpec& spec) {
  if (Status s = spec.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "expand_campaign");
  std::vector<TrialSpec> out;
  out.reserve(spec.size());
  for (WorldKind w : spec.worlds)
    for (Sensing sensing : spec.sensings)
      for (Method m : spec.methods)
        for (std::uint64_t seed : spec.seeds) {
          TrialSpec t = spec.base;
          t.world = w;
          t.sensing = sensing;
          t.method = m;
          t.seed = seed;
          out.push_back(std::move(t));
        }
  return out;
}

Status Shard::validate() const {
  if (count < 1) return Status::failure("shard count must be >= 1, got " + std::to_string(count));
  if (index < 1 || index > count)
    return Status::failure("shard index must be in 1.." + std::to_string(count) + ", got " + std::to_string(index));
  return Status::ok();
}

Shard parse_shard(std::string_view text) {
  const std::string t = trim(text);
  const std::size_t slash = t.find('/');
  auto fail = [&](const std::string& why) {
    return Error(ErrorCode::InvalidArgument, "bad shard \"" + std::string(text) + "\": " + why, "--shard");
  };
  if (slash == std::string::npos) throw fail("expected k/n, e.g. 2/8");
  const auto k = parse_u64(std::string_view(t).substr(0, slash));
  const auto n = parse_u64(std::string_view(t).substr(slash + 1));
  if (!k || !n) throw fail("expected k/n with two whole numbers, e.g. 2/8");
  if (*n < 1 || *n > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) throw fail("n must be >= 1");
  if (*k < 1 || *k > *n) throw fail("k must be in 1.." + std::to_string(*n) + " (shards are numbered from 1)");
  return Shard{static_cast<int>(*k), static_cast<int>(*n)};
}

std::vector<TrialSpec> select_shard(const std::vector<TrialSpec>& specs, Shard shard) {
  if (Status s = shard.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "select_shard");
  std::vector<TrialSpec> out;
  const auto n = static_cast<std::size_t>(shard.count), k = static_cast<std::size_t>(shard.index - 1);
  for (std::size_t i = k; i < specs.size(); i += n) out.push_back(specs[i]);
  return out;
}

std::vector<std::uint64_t> parse_seed_list(std::string_view text) {
  auto fail = [&](const std::string& why) {
    return Error(ErrorCode::InvalidArgument, "bad seed list \"" + std::string(text) + "\": " + why, "--seeds");
  };
  std::vector<std::uint64_t> seeds;
  std::unordered_set<std::uint64_t> seen;
  std::size_t pos = 0;
  if (trim(text).empty()) throw fail("empty");
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = trim(text.substr(pos, comma - pos));
    pos = comma + 1;
    if (item.empty()) throw fail("empty item");
    const std::size_t dash = item.find('-');
    std::uint64_t lo = 0, hi = 0;
    if (dash == std::string::npos) {
      const auto v = parse_u64(item);
      if (!v) throw fail("\"" + item + "\" is not a seed (a whole number >= 0) or a range a-b");
      lo = hi = *v;
    } else {
      const auto a = parse_u64(trim(std::string_view(item).substr(0, dash)));
      const auto b = parse_u64(trim(std::string_view(item).substr(dash + 1)));
      if (!a || !b) throw fail("\"" + item + "\" is not a range a-b of whole numbers >= 0");
      if (*a > *b) throw fail("range \"" + item + "\" runs backwards (need a <= b)");
      lo = *a;
      hi = *b;
    }
    if (hi - lo >= kMaxSeeds || seeds.size() + (hi - lo + 1) > kMaxSeeds)
      throw fail("more than " + std::to_string(kMaxSeeds) + " seeds");
    for (std::uint64_t s = lo;; ++s) {
      if (!seen.insert(s).second) throw fail("seed " + std::to_string(s) + " appears twice");
      seeds.push_back(s);
      if (s == hi) break;
    }
  }
  return seeds;
}

// ---- running ----------------------------------------------------------------------------------

TrialResult result_for(const TrialSpec& spec) {
  TrialResult r;
  r.world = std::string(to_string(spec.world));
  r.seed = spec.seed;
  r.method = std::string(to_string(spec.method));
  r.sensing = std::string(to_string(spec.sensing));
  return r;
}

bool is_error_result(const TrialResult& result) {
  return !result.success && result.message.compare(0, kTrialErrorPrefix.size(), kTrialErrorPrefix) == 0;
}

std::vector<TrialResult> run_campaign(const std::vector<TrialSpec>& specs, const CampaignOptions& options) {
  const std::size_t total = specs.size();
  std::vector<TrialResult> results(total);
  if (total == 0) return results;
  int jobs = options.jobs;
  if (jobs <= 0) jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  jobs = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(jobs), total));
  const TrialRunner runner = options.runner ? options.runner : TrialRunner(&run_trial);

  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};  // set when a callback threw: no new trials start
  std::mutex mutex;
  std::vector<char> finished(total, 0);
  std::size_t done = 0, delivered = 0;
  std::exception_ptr callback_error;

  auto worker = [&] {
    for (;;) {
      if (stop.load()) return;
      const std::size_t i = next.fetch_add(1);
      if (i >= total) return;
      const TrialSpec& spec = specs[i];
      TrialResult r;
      try {
        r = runner(spec);
      } catch (const std::exception& e) {
        r = TrialResult{};
        r.message = std::string(kTrialErrorPrefix) + e.what();
      } catch (...) {
        r = TrialResult{};
        r.message = std::string(kTrialErrorPrefix) + "unknown exception";
      }
      // The identity of a result is its spec's, whatever the runner said.
      const TrialResult id = result_for(spec);
      r.world = id.world;
      r.seed = id.seed;
      r.method = id.method;
      r.sensing = id.sensing;

      std::lock_guard<std::mutex> lock(mutex);
      results[i] = std::move(r);
      finished[i] = 1;
      ++done;
      if (callback_error) continue;
      try {
        if (options.progress) options.progress(done, total, results[i]);
        while (delivered < total && finished[delivered]) {
          if (options.sink) options.sink(delivered, results[delivered]);
          if (!options.keep_paths) {
            results[delivered].path.clear();
            results[delivered].path.shrink_to_fit();
            results[delivered].plans.clear();
            results[delivered].plans.shrink_to_fit();
          }
          ++delivered;
        }
      } catch (...) {
        callback_error = std::current_exception();
        stop.store(true);
      }
    }
  };

  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(jobs - 1));
  try {
    for (int t = 1; t < jobs; ++t) threads.emplace_back(worker);
  } catch (...) {
    // Could not start more threads: run on those we have.
  }
  worker();
  for (auto& th : threads) th.join();
  if (callback_error) std::rethrow_exception(callback_error);
  return results;
}

// ---- JSON writing -----------------------------------------------------------------------------

namespace {

void put_string(std::string& out, const std::string& s) {
  out += '"';
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  out += '"';
}

void put_double(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

template <typename Int>
void put_int(std::string& out, Int v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

// The record fields, in order, with how to write and read each.
enum class FieldType { String, U64, Int, Bool, Double };
struct Field {
  const char* name;
  FieldType type;
  std::string TrialResult::*s = nullptr;
  std::uint64_t TrialResult::*u = nullptr;
  int TrialResult::*i = nullptr;
  bool TrialResult::*b = nullptr;
  double TrialResult::*d = nullptr;
};

Field str(const char* n, std::string TrialResult::*m) { Field f{n, FieldType::String}; f.s = m; return f; }
Field u64(const char* n, std::uint64_t TrialResult::*m) { Field f{n, FieldType::U64}; f.u = m; return f; }
Field integer(const char* n, int TrialResult::*m) { Field f{n, FieldType::Int}; f.i = m; return f; }
Field boolean(const char* n, bool TrialResult::*m) { Field f{n, FieldType::Bool}; f.b = m; return f; }
Field dbl(const char* n, double TrialResult::*m) { Field f{n, FieldType::Double}; f.d = m; return f; }

const std::vector<Field>& fields() {
  static const std::vector<Field> f = {
      str("world", &TrialResult::world),
      u64("seed", &TrialResult::seed),
      str("method", &TrialResult::method),
      str("sensing", &TrialResult::sensing),
      boolean("success", &TrialResult::success),
      boolean("collided", &TrialResult::collided),
      boolean("timed_out", &TrialResult::timed_out),
      dbl("move_time_s", &TrialResult::move_time_s),
      dbl("fly_time_s", &TrialResult::fly_time_s),
      dbl("drive_time_s", &TrialResult::drive_time_s),
      dbl("energy_j", &TrialResult::energy_j),
      integer("mode_switches", &TrialResult::mode_switches),
      integer("replans", &TrialResult::replans),
      dbl("plan_ms_median", &TrialResult::plan_ms_median),
      dbl("plan_ms_p95", &TrialResult::plan_ms_p95),
      dbl("esdf_ms_median", &TrialResult::esdf_ms_median),
      dbl("map_ms_median", &TrialResult::map_ms_median),
      dbl("ssc_ms_median", &TrialResult::ssc_ms_median),
      dbl("path_length_m", &TrialResult::path_length_m),
      str("message", &TrialResult::message),
  };
  return f;
}

}  // namespace

std::string to_json(const TrialResult& r) {
  std::string out;
  out.reserve(512);
  out += '{';
  bool first = true;
  for (const Field& f : fields()) {
    if (!first) out += ',';
    first = false;
    out += '"';
    out += f.name;
    out += "\":";
    switch (f.type) {
      case FieldType::String: put_string(out, r.*(f.s)); break;
      case FieldType::U64: put_int(out, r.*(f.u)); break;
      case FieldType::Int: put_int(out, r.*(f.i)); break;
      case FieldType::Bool: out += (r.*(f.b)) ? "true" : "false"; break;
      case FieldType::Double: put_double(out, r.*(f.d)); break;
    }
  }
  out += '}';
  return out;
}

std::string to_json(const TrialPlanEvent& e) {
  const plan::PlanAttempt& a = e.attempt;
  std::string out;
  out.reserve(512);
  bool first = true;
  const auto key = [&](const char* k) {
    out += first ? "{\"" : ",\"";
    first = false;
    out += k;
    out += "\":";
  };
  const auto num = [&](const char* k, double v) {
    key(k);
    put_double(out, v);
  };
  const auto vec = [&](const char* k, const Eigen::Vector3d& v) {
    static const char* const axes[3] = {"_x", "_y", "_z"};
    for (int i = 0; i < 3; ++i) num((std::string(k) + axes[i]).c_str(), v[i]);
  };
  num("t", e.t);
  key("stage");
  put_int(out, a.stage);
  vec("start", a.start.p);
  num("start_speed", a.start.v.norm());
  key("start_mode");
  put_string(out, std::string(plan::to_string(a.start.mode)));
  vec("target", a.target.p);
  key("status");
  put_string(out, std::string(plan::to_string(a.status)));
  key("adopted");
  out += a.adopted ? "true" : "false";
  num("duration_s", a.duration);
  num("fly_time_s", a.fly_time);
  vec("end", a.end);
  vec("min", a.extent.min);
  vec("max", a.extent.max);
  num("total_ms", a.timings.total_ms);
  num("front_end_ms", a.timings.front_end_ms);
  num("optimize_ms", a.timings.optimize_ms);
  num("refine_ms", a.timings.refine_ms);
  num("map_prep_ms", a.timings.map_prep_ms);
  key("expansions");
  put_int(out, a.expansions);
  key("message");
  put_string(out, a.message);
  out += '}';
  return out;
}

std::string trial_trace_filename(const TrialResult& r) {
  return r.world + "-" + std::to_string(r.seed) + "-" + r.method + "-" + r.sensing + ".plans.jsonl";
}

// ---- JSON reading -----------------------------------------------------------------------------

namespace {

// A strict reader for one flat JSON object (RFC 8259 grammar; values are strings, numbers,
// true, false or null; nested values are rejected because no record field holds one).
class FlatJsonReader {
 public:
  explicit FlatJsonReader(std::string_view text) : s_(text) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(ErrorCode::ParseError, "column " + std::to_string(pos_ + 1) + ": " + what);
  }

  void skip_ws() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\r' || s_[pos_] == '\n')) ++pos_;
  }
  bool at_end() const { return pos_ >= s_.size(); }
  char peek() const { return at_end() ? '\0' : s_[pos_]; }
  void expect(char c, const char* context) {
    skip_ws();
    if (peek() != c) fail(std::string("expected '") + c + "' " + context + found());
    ++pos_;
  }
  std::string found() const {
    if (at_end()) return ", found the end of the line";
    const unsigned char c = static_cast<unsigned char>(s_[pos_]);
    if (c < 0x20 || c >= 0x7f) {
      char buf[32];
      std::snprintf(buf, sizeof buf, ", found byte 0x%02x", c);
      return buf;
    }
    return std::string(", found '") + s_[pos_] + "'";
  }

  static void append_utf8(std::string& out, std::uint32_t cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xc0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3f));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xe0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (cp & 0x3f));
    } else {
      out += static_cast<char>(0xf0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3f));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (cp & 0x3f));
    }
  }

  std::uint32_t hex4() {
    if (pos_ + 4 > s_.size()) fail("truncated \\u escape");
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = s_[pos_++];
      v <<= 4;
      if (c >= '0' && c <= '9') v |= static_cast<std::uint32_t>(c - '0');
      else if (c >= 'a' && c <= 'f') v |= static_cast<std::uint32_t>(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F') v |= static_cast<std::uint32_t>(c - 'A' + 10);
      else { --pos_; fail("bad hex digit in \\u escape"); }
    }
    return v;
  }

  // At the opening quote.
  std::string string_value() {
    if (peek() != '"') fail("expected a string" + found());
    ++pos_;
    std::string out;
    for (;;) {
      if (at_end()) fail("unterminated string");
      const char c = s_[pos_];
      if (c == '"') {
        ++pos_;
        return out;
      }
      if (static_cast<unsigned char>(c) < 0x20) fail("raw control character in a string (escape it)");
      if (c != '\\') {
        out += c;
        ++pos_;
        continue;
      }
      ++pos_;
      if (at_end()) fail("unterminated escape");
      const char e = s_[pos_++];
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          std::uint32_t cp = hex4();
          if (cp >= 0xd800 && cp <= 0xdbff) {
            if (pos_ + 2 > s_.size() || s_[pos_] != '\\' || s_[pos_ + 1] != 'u') fail("unpaired surrogate in \\u escape");
            pos_ += 2;
            const std::uint32_t lo = hex4();
            if (lo < 0xdc00 || lo > 0xdfff) fail("unpaired surrogate in \\u escape");
            cp = 0x10000 + ((cp - 0xd800) << 10) + (lo - 0xdc00);
          } else if (cp >= 0xdc00 && cp <= 0xdfff) {
            fail("unpaired surrogate in \\u escape");
          }
          append_utf8(out, cp);
          break;
        }
        default: --pos_; fail(std::string("bad escape \\") + e);
      }
    }
  }

  // A JSON number token; returns its text and whether it is an integer (no fraction, no exponent).
  std::string_view number_token(bool& integer) {
    const std::size_t start = pos_;
    if (peek() == '-') ++pos_;
    if (peek() == '0') {
      ++pos_;
      if (peek() >= '0' && peek() <= '9') fail("leading zeros are not allowed in numbers");
    } else if (peek() >= '1' && peek() <= '9') {
      while (peek() >= '0' && peek() <= '9') ++pos_;
    } else {
      fail("expected a number" + found());
    }
    integer = true;
    if (peek() == '.') {
      integer = false;
      ++pos_;
      if (!(peek() >= '0' && peek() <= '9')) fail("expected a digit after '.'");
      while (peek() >= '0' && peek() <= '9') ++pos_;
    }
    if (peek() == 'e' || peek() == 'E') {
      integer = false;
      ++pos_;
      if (peek() == '+' || peek() == '-') ++pos_;
      if (!(peek() >= '0' && peek() <= '9')) fail("expected a digit in the exponent");
      while (peek() >= '0' && peek() <= '9') ++pos_;
    }
    return s_.substr(start, pos_ - start);
  }

  bool literal(const char* word) {
    const std::string_view w(word);
    if (s_.substr(pos_, w.size()) != w) return false;
    pos_ += w.size();
    return true;
  }

  std::size_t pos() const { return pos_; }
  void set_pos(std::size_t p) { pos_ = p; }

 private:
  std::string_view s_;
  std::size_t pos_ = 0;
};

std::string type_name(FieldType t) {
  switch (t) {
    case FieldType::String: return "a string";
    case FieldType::U64: return "a whole number >= 0";
    case FieldType::Int: return "a whole number";
    case FieldType::Bool: return "true or false";
    case FieldType::Double: return "a number or null";
  }
  return "?";
}

}  // namespace

TrialResult parse_trial_json(std::string_view line) {
  FlatJsonReader in(line);
  TrialResult r;
  const auto& fs = fields();
  std::vector<char> seen(fs.size(), 0);
  in.expect('{', "at the start of a trial record");
  in.skip_ws();
  if (in.peek() == '}') in.fail("empty object: a trial record needs its fields");
  for (;;) {
    in.skip_ws();
    const std::size_t key_pos = in.pos();
    const std::string key = in.string_value();
    std::size_t idx = fs.size();
    for (std::size_t k = 0; k < fs.size(); ++k)
      if (key == fs[k].name) idx = k;
    if (idx == fs.size()) {
      in.set_pos(key_pos);
      in.fail("unknown key \"" + key + "\"");
    }
    if (seen[idx]) {
      in.set_pos(key_pos);
      in.fail("duplicate key \"" + key + "\"");
    }
    seen[idx] = 1;
    in.expect(':', ("after key \"" + key + "\"").c_str());
    in.skip_ws();
    const Field& f = fs[idx];
    const std::size_t value_pos = in.pos();
    auto wrong_type = [&]() {
      in.set_pos(value_pos);
      in.fail("\"" + key + "\" must be " + type_name(f.type));
    };
    const char c = in.peek();
    switch (f.type) {
      case FieldType::String:
        if (c != '"') wrong_type();
        r.*(f.s) = in.string_value();
        break;
      case FieldType::Bool:
        if (in.literal("true")) r.*(f.b) = true;
        else if (in.literal("false")) r.*(f.b) = false;
        else wrong_type();
        break;
      case FieldType::U64:
      case FieldType::Int:
      case FieldType::Double: {
        if (f.type == FieldType::Double && in.literal("null")) {
          r.*(f.d) = std::numeric_limits<double>::quiet_NaN();
          break;
        }
        if (c != '-' && !(c >= '0' && c <= '9')) wrong_type();
        bool integer = false;
        const std::string_view tok = in.number_token(integer);
        const char* b = tok.data();
        const char* e = tok.data() + tok.size();
        if (f.type == FieldType::Double) {
          double v = 0;
          const auto res = std::from_chars(b, e, v);
          if (res.ec != std::errc() || res.ptr != e || !std::isfinite(v)) {
            in.set_pos(value_pos);
            in.fail("\"" + key + "\": number out of range");
          }
          r.*(f.d) = v;
        } else if (f.type == FieldType::U64) {
          std::uint64_t v = 0;
          const auto res = std::from_chars(b, e, v);
          if (!integer || tok[0] == '-' || res.ec != std::errc() || res.ptr != e) {
            in.set_pos(value_pos);
            in.fail("\"" + key + "\" must be a whole number in 0..18446744073709551615");
          }
          r.*(f.u) = v;
        } else {
          int v = 0;
          const auto res = std::from_chars(b, e, v);
          if (!integer || res.ec != std::errc() || res.ptr != e) {
            in.set_pos(value_pos);
            in.fail("\"" + key + "\" must be a whole number in the int range");
          }
          r.*(f.i) = v;
        }
        break;
      }
    }
    in.skip_ws();
    if (in.peek() == ',') {
      in.set_pos(in.pos() + 1);
      continue;
    }
    if (in.peek() == '}') {
      in.set_pos(in.pos() + 1);
      break;
    }
    in.fail("expected ',' or '}' after the value of \"" + key + "\"" + in.found());
  }
  in.skip_ws();
  if (!in.at_end()) in.fail("unexpected text after the object" + in.found());
  std::string missing;
  for (std::size_t k = 0; k < fs.size(); ++k)
    if (!seen[k]) missing += std::string(missing.empty() ? "" : ", ") + fs[k].name;
  if (!missing.empty()) in.fail("missing field(s): " + missing);
  return r;
}

void write_jsonl(std::ostream& out, const std::vector<TrialResult>& results) {
  for (const TrialResult& r : results) out << to_json(r) << '\n';
}

std::vector<TrialResult> read_jsonl(std::istream& in, const std::string& source) {
  std::vector<TrialResult> out;
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      out.push_back(parse_trial_json(line));
    } catch (const Error& e) {
      throw Error(ErrorCode::ParseError, e.message(), source + ":" + std::to_string(number));
    }
  }
  if (in.bad()) throw Error(ErrorCode::IoError, "read failed", source);
  return out;
}

std::vector<TrialResult> read_jsonl_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(ErrorCode::IoError, "cannot open for reading", path);
  return read_jsonl(f, path);
}

void write_jsonl_file(const std::string& path, const std::vector<TrialResult>& results) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw Error(ErrorCode::IoError, "cannot open for writing", path);
  write_jsonl(f, results);
  f.close();
  if (!f) throw Error(ErrorCode::IoError, "write failed", path);
}

}  // namespace henav::sim
