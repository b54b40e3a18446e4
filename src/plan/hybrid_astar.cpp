// Energy-aware kinodynamic hybrid A* (see include/henav/plan/hybrid_astar.hpp for the design and
// docs/plan-frontend.md for the parameters and measurements).
#include "henav/plan/hybrid_astar.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <complex>
#include <functional>
#include <limits>
#include <sstream>
#include <utility>

#include "henav/core/error.hpp"
#include "henav/plan/detail/body_clearance.hpp"
#include "henav/plan/detail/ground_field.hpp"
#include "henav/plan/detail/hybrid_astar_math.hpp"

namespace henav::plan {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kHorizonMargin = 0.5;  // m, see exit_distance
// With horizon_towards_goal a node on the horizon ends the search only when it is this fraction
// of the horizon closer to the goal than the start (about 60 degrees either side of the goal
// direction). Any node on the ring (FP) let a search blocked ahead end behind the robot, and the
// robot flew back and forth.
constexpr double kHorizonProgress = 0.5;
constexpr double kCellBias = 1e-6;     // keeps exact cell boundaries (z = ground height) stable
constexpr std::size_t kPoolGrowth = 4096;  // nodes the pool first grows to
constexpr double kHeadingSlack = 0.05; // rad, numerical slack of the ground heading check

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  return a - kPi;
}

bool finite_pos(double x) { return std::isfinite(x) && x > 0.0; }

std::vector<double> linspace_sym(double a, int n) {
  std::vector<double> out;
  if (n <= 1) {
    out.push_back(0.0);
    return out;
  }
  for (int i = 0; i < n; ++i) out.push_back(-a + 2.0 * a * i / (n - 1));
  return out;
}

std::size_t next_pow2(std::size_t n) {
  std::size_t p = 1;
  while (p < n) p <<= 1;
  return p;
}

std::uint64_t mix(std::uint64_t h) {
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  h *= 0xc4ceb9fe1a85ec53ULL;
  h ^= h >> 33;
  return h;
}

// Integral of |a|^2 over a Polynomial segment (a(t) = 2 c2 + 6 c3 t).
double poly_effort(const PathSegment& s) {
  const double T = s.duration;
  const Eigen::Vector3d a0 = 2.0 * s.c2;
  const Eigen::Vector3d a1 = 6.0 * s.c3;
  return a0.squaredNorm() * T + a0.dot(a1) * T * T + a1.squaredNorm() * T * T * T / 3.0;
}

// Integral of |a|^2 over a Unicycle segment: a_lon^2 + (s yaw_rate)^2 while moving.
double unicycle_effort(const PathSegment& s) {
  double te = s.duration;
  if (s.accel_lon < 0.0) te = std::min(te, s.speed0 / -s.accel_lon);
  const double a = s.accel_lon, w = s.yaw_rate, s0 = s.speed0;
  return a * a * te + w * w * (s0 * s0 * te + s0 * a * te * te + a * a * te * te * te / 3.0);
}

// Upper bound on the distance travelled along a segment.
double length_bound(const PathSegment& s) {
  const double T = s.duration;
  if (s.kind == SegmentKind::Unicycle) {
    const double s_end = std::max(0.0, s.speed0 + s.accel_lon * T);
    return std::max(s.speed0, s_end) * T;
  }
  return s.v0.norm() * T + s.c2.norm() * T * T + s.c3.norm() * T * T * T;
}

}  // namespace

// ------------------------------------------------------------------------------------------
// Params, segments, result

Status HybridAStarParams::validate() const {
  auto fail = [](const char* f, const char* what) {
    return Status::failure(std::string("HybridAStarParams.") + f + " " + what);
  };
  if (!finite_pos(max_tau)) return fail("max_tau", "must be finite and > 0");
  if (duration_samples < 1) return fail("duration_samples", "must be >= 1");
  if (accel_samples < 1) return fail("accel_samples", "must be >= 1");
  if (takeoff_accel_samples < 0) return fail("takeoff_accel_samples", "must be >= 0");
  if (!finite_pos(init_max_tau)) return fail("init_max_tau", "must be finite and > 0");
  if (init_duration_samples < 1) return fail("init_duration_samples", "must be >= 1");
  if (!finite_pos(resolution)) return fail("resolution", "must be finite and > 0");
  if (!finite_pos(time_resolution)) return fail("time_resolution", "must be finite and > 0");
  if (!(std::isfinite(lambda_heu) && lambda_heu >= 0.0)) return fail("lambda_heu", "must be finite and >= 0");
  if (!(std::isfinite(escalation_factor) && escalation_factor >= 1.0))
    return fail("escalation_factor", "must be finite and >= 1");
  if (!(std::isfinite(max_lambda_heu) && max_lambda_heu >= lambda_heu))
    return fail("max_lambda_heu", "must be finite and >= lambda_heu");
  if (!(std::isfinite(tie_breaker) && tie_breaker >= 0.0)) return fail("tie_breaker", "must be finite and >= 0");
  if (!finite_pos(w_time)) return fail("w_time", "must be finite and > 0");
  if (!finite_pos(horizon)) return fail("horizon", "must be finite and > 0");
  if (check_num < 1) return fail("check_num", "must be >= 1");
  if (pool_size < 1 || pool_size > (std::size_t{1} << 30)) return fail("pool_size", "must be in [1, 2^30]");
  if (!(std::isfinite(max_search_time_ms) && max_search_time_ms >= 0.0))
    return fail("max_search_time_ms", "must be finite and >= 0");
  if (!(std::isfinite(near_end_distance) && near_end_distance >= 0.0))
    return fail("near_end_distance", "must be finite and >= 0");
  if (Status s = energy.validate(); !s) return Status::failure("HybridAStarParams.energy: " + s.message());
  if (!(std::isfinite(w_energy) && w_energy >= 0.0)) return fail("w_energy", "must be finite and >= 0");
  if (!std::isfinite(tabv_flying_cost) || !std::isfinite(tabv_flying_cost_base))
    return fail("tabv_flying_cost", "and tabv_flying_cost_base must be finite");
  if (!finite_pos(tabv_barrier_max)) return fail("tabv_barrier_max", "must be finite and > 0");
  if (!std::isfinite(floor_height)) return fail("floor_height", "must be finite");
  if (!finite_pos(ground_judge)) return fail("ground_judge", "must be finite and > 0");
  if (!(std::isfinite(ground_hysteresis) && ground_hysteresis >= 0.0 && ground_hysteresis < ground_judge))
    return fail("ground_hysteresis", "must be in [0, ground_judge)");
  if (ground_accel_samples < 1) return fail("ground_accel_samples", "must be >= 1");
  if (yaw_rate_samples < 1) return fail("yaw_rate_samples", "must be >= 1");
  if (!finite_pos(max_yaw_rate)) return fail("max_yaw_rate", "must be finite and > 0");
  if (!finite_pos(turn_in_place_rate)) return fail("turn_in_place_rate", "must be finite and > 0");
  if (turn_in_place_headings < 1) return fail("turn_in_place_headings", "must be >= 1");
  if (!finite_pos(stopped_speed)) return fail("stopped_speed", "must be finite and > 0");
  if (!(std::isfinite(landing_max_height) && landing_max_height >= 0.0))
    return fail("landing_max_height", "must be finite and >= 0");
  if (!(std::isfinite(unknown_near_radius) && unknown_near_radius >= 0.0))
    return fail("unknown_near_radius", "must be finite and >= 0");
  if (map_inflation_cells < 0 || map_inflation_cells > 16) return fail("map_inflation_cells", "must be in [0, 16]");
  if (!(std::isfinite(body_margin) && body_margin >= 0.0)) return fail("body_margin", "must be finite and >= 0");
  if (!(std::isfinite(ground_heading_margin) && ground_heading_margin >= body_margin))
    return fail("ground_heading_margin", "must be finite and >= body_margin");
  if (!(std::isfinite(aerial_heading_tolerance) && aerial_heading_tolerance >= 0.0 && aerial_heading_tolerance <= 1.6))
    return fail("aerial_heading_tolerance", "must be in [0, 1.6] rad");
  return Status::ok();
}

PathSample PathSegment::evaluate(double tl) const {
  tl = std::clamp(tl, 0.0, duration);
  PathSample s;
  s.t = t0 + tl;
  s.mode = mode;
  if (kind == SegmentKind::Polynomial) {
    s.p = p0 + tl * (v0 + tl * (c2 + tl * c3));
    s.v = v0 + tl * (2.0 * c2 + 3.0 * tl * c3);
    s.a = 2.0 * c2 + 6.0 * tl * c3;
    s.yaw = s.v.head<2>().norm() > 1e-3 ? std::atan2(s.v.y(), s.v.x()) : yaw0;
    return s;
  }
  // Unicycle: speed falls to 0 and stays there (the heading keeps turning: a turn in place).
  double t_stop = kInf;
  if (accel_lon < 0.0) t_stop = speed0 / -accel_lon;
  const double te = std::min(tl, t_stop);
  const double w = yaw_rate, a = accel_lon;
  const std::complex<double> rot0 = std::polar(1.0, yaw0);
  std::complex<double> integral;
  if (std::abs(w * te) < 1e-6) {
    integral = std::complex<double>(speed0 * te + 0.5 * a * te * te, w * (0.5 * speed0 * te * te + a * te * te * te / 3.0));
  } else {
    const std::complex<double> e = std::polar(1.0, w * te);
    const std::complex<double> iw(0.0, w);
    integral = ((speed0 + a * te) * e - speed0) / iw + a * (e - 1.0) / (w * w);
  }
  integral *= rot0;
  s.p = Eigen::Vector3d(p0.x() + integral.real(), p0.y() + integral.imag(), p0.z());
  s.yaw = yaw0 + w * tl;
  const double c = std::cos(s.yaw), sn = std::sin(s.yaw);
  if (tl < t_stop) {
    const double sp = std::max(0.0, speed0 + a * tl);
    s.v = Eigen::Vector3d(sp * c, sp * sn, 0.0);
    s.a = Eigen::Vector3d(a * c - sp * w * sn, a * sn + sp * w * c, 0.0);
  } else {
    s.v.setZero();
    s.a.setZero();
  }
  s.yaw = wrap_angle(s.yaw);
  return s;
}

Eigen::Vector3d PathSegment::position(double tl) const {
  tl = std::clamp(tl, 0.0, duration);
  if (kind == SegmentKind::Polynomial) return p0 + tl * (v0 + tl * (c2 + tl * c3));
  double te = tl;
  if (accel_lon < 0.0) te = std::min(te, speed0 / -accel_lon);
  const double w = yaw_rate, a = accel_lon;
  double ix, iy;  // the rotated integral of the speed, as in evaluate()
  if (std::abs(w * te) < 1e-6) {
    const double along = speed0 * te + 0.5 * a * te * te;
    const double across = w * (0.5 * speed0 * te * te + a * te * te * te / 3.0);
    ix = along;
    iy = across;
  } else {
    const double c = std::cos(w * te), s = std::sin(w * te);
    const double sp = speed0 + a * te;
    // ((sp e - speed0) / (i w)) + a (e - 1) / w^2, e = c + i s
    ix = (sp * s) / w + a * (c - 1.0) / (w * w);
    iy = -(sp * c - speed0) / w + a * s / (w * w);
  }
  const double c0 = std::cos(yaw0), s0 = std::sin(yaw0);
  return Eigen::Vector3d(p0.x() + c0 * ix - s0 * iy, p0.y() + s0 * ix + c0 * iy, p0.z());
}

PathSample SearchResult::at(double t) const {
  std::size_t i = 0;
  while (i + 1 < segments.size() && t >= segments[i + 1].t0) ++i;
  return segments[i].evaluate(t - segments[i].t0);
}

std::vector<PathSample> SearchResult::sample(double dt) const {
  if (!(dt > 0.0) || segments.empty()) return path;
  std::vector<PathSample> out;
  const double T = duration();
  const auto n = static_cast<std::size_t>(std::floor(T / dt + 1e-9));
  out.reserve(n + 2);
  std::size_t seg = 0;
  for (std::size_t i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) * dt;
    while (seg + 1 < segments.size() && t >= segments[seg].t0 + segments[seg].duration) ++seg;
    out.push_back(segments[seg].evaluate(t - segments[seg].t0));
  }
  if (out.empty() || out.back().t < T - 1e-9) out.push_back(segments.back().end());
  // The start is in the start's mode: a path that takes off (lands) at once then counts that
  // switch (the first segment alone would give t = 0 its own mode).
  if (!path.empty()) out.front().mode = path.front().mode;
  return out;
}

// ------------------------------------------------------------------------------------------
// Implementation

struct HybridAStar::Impl {
  enum class NodeState : std::uint8_t { Open = 1, Closed = 2, Dead = 3 };  // Dead: its primitive collides

  struct Key {
    std::int32_t x = 0, y = 0, z = 0, t = 0, mode = 0;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z && t == o.t && mode == o.mode; }
  };

  // The primitive from the parent: up to two segments (turn in place, then drive).
  struct Prim {
    PathSegment seg[2];
    int count = 0;
  };

  struct Node {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    double yaw = kNaN;  // ground heading; NaN = free (unknown at rest)
    double t = 0.0;
    double g = 0.0, f = 0.0, pen = 0.0;
    int parent = -1;
    Mode mode = Mode::Ground;
    NodeState state = NodeState::Open;
    bool verified = true;  // false: the primitive from the parent is not collision-checked yet (lazy)
    Key key;
    Prim prim;
  };

  struct HashSlot {
    Key key;
    std::int32_t node = -1;
    std::uint32_t gen = 0;
  };

  explicit Impl(const HybridAStarParams& p) : params(p) {
    // Address space for the whole pool, pages touched only as searches use them: resizing it
    // up front faulted in 20 MB per front end (~100 ms on this VM, paid again by the any-yaw
    // front end inside the plan call that first needs it). resize() within the reserved
    // capacity never moves the nodes, so references into the pool stay valid.
    nodes.reserve(params.pool_size);
    table.resize(next_pow2(2 * params.pool_size + 16));
    heap.reserve(std::min<std::size_t>(4 * params.pool_size, std::size_t{1} << 22));
    accel_set = linspace_sym(1.0, params.accel_samples);
    takeoff_set = linspace_sym(1.0, params.takeoff_accel_samples > 0 ? params.takeoff_accel_samples : params.accel_samples);
    ground_accel_set = linspace_sym(1.0, params.ground_accel_samples);
    yaw_rate_set = linspace_sym(params.max_yaw_rate, params.yaw_rate_samples);
    const std::size_t most = static_cast<std::size_t>(std::max({params.accel_samples, params.ground_accel_samples,
                                                                params.takeoff_accel_samples}));
    acc_x.reserve(most);
    acc_y.reserve(most);
    acc_z.reserve(most);
  }

  HybridAStarParams params;
  std::vector<Node> nodes;
  std::size_t used = 0;
  std::vector<HashSlot> table;
  detail::BodyClearance clearance;
  detail::BodyClearance field_clearance;  // the search's, half a cell narrower (GroundDistanceField)
  detail::GroundDistanceField field;
  std::uint32_t gen = 0;
  std::vector<std::pair<double, std::int32_t>> heap;
  std::vector<double> accel_set, takeoff_set, ground_accel_set, yaw_rate_set;  // accel sets are unit-scaled
  std::vector<double> acc_x, acc_y, acc_z;  // per-expansion scratch: one axis' accelerations (m/s^2)

  // Per-search context.
  const map::OccupancyQuery* map = nullptr;
  double map_res = 0.1;
  double ground_z = 0.1;
  double vmax = 2.0, amax = 3.0;
  Eigen::Vector3d goal = Eigen::Vector3d::Zero();
  Mode goal_mode = Mode::Ground;
  double goal_tol = 0.3;
  Eigen::Vector3d start_p = Eigen::Vector3d::Zero();
  bool goal_beyond_horizon = false;
  double start_goal_distance = 0.0;
  double horizon = 7.5;  // params.horizon, or less where the map ends first (see search())
  double tau_scale = 1.0;  // primitive durations x this (0.5 in the boxed-in retry)
  bool unknown_near = false;  // Unknown near the start blocks the body (unknown_near_radius)
  std::size_t body_checks_before = 0;  // clearance evaluations before the unknown-free reset
  double rho_h = 10.0;
  double rho_air = 10.0;  // cost rate of flight: w_time + w_energy * fly / drive power
  double lambda = 2.0;  // current heuristic weight (lambda_heu, raised by escalations)
  Eigen::Vector3d body_reach = Eigen::Vector3d::Zero();
  bool heading_aware = false;  // params.heading_aware_body, for a box body
  double sample_spacing = 0.02;
  SearchStats* stats = nullptr;
  bool pool_full = false;

  // Horizontal distance from p along the line to q until it leaves `b` (in x and y; floor and
  // ceiling bound z) shrunk by the body's reach and kHorizonMargin; infinite when q is inside `b`.
  // The margin leaves the search a band to put its nodes in (with one cell, a walled corridor's
  // band was too thin for the 0.6 s lattice). A p inside that band (a start near the edge, or
  // anywhere across bounds narrower than two bands: a geofenced corridor) widens the band to
  // itself on that axis: the line then ends where it leaves past p, not at infinity (an
  // infinite horizon lay outside the bounds and every search explored all of them).
  double exit_distance(const Aabb& b, const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
    const Eigen::Vector2d p2 = p.head<2>();
    const Eigen::Vector2d lo =
        (b.min.head<2>() + body_reach.head<2>() + Eigen::Vector2d::Constant(kHorizonMargin)).cwiseMin(p2);
    const Eigen::Vector2d hi =
        (b.max.head<2>() - body_reach.head<2>() - Eigen::Vector2d::Constant(kHorizonMargin)).cwiseMax(p2);
    const Eigen::Vector3d d = q - p;
    if (d.norm() < 1e-9 || b.contains(q)) return kInf;
    double t = 1.0;
    for (int a = 0; a < 2; ++a) {
      if (d[a] > 1e-12) t = std::min(t, (hi[a] - p[a]) / d[a]);
      if (d[a] < -1e-12) t = std::min(t, (lo[a] - p[a]) / d[a]);
    }
    return std::max(0.0, t) * d.norm();
  }

  // ---- body clearance ----
  //
  // The body (any yaw) fits at p when every map cell meeting the box p +- (footprint radius of
  // the body grown by body_margin, same, half height + margin) is free: detail::BodyClearance,
  // exact and cached per cell range in a dense array (one lookup per sample once warm).

  Eigen::Vector3i cell_of(const Eigen::Vector3d& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / map_res + kCellBias)),
                           static_cast<int>(std::floor(p.y() / map_res + kCellBias)),
                           static_cast<int>(std::floor(p.z() / map_res + kCellBias)));
  }

  bool point_free(const Eigen::Vector3d& p) { return clearance.free(p); }
  // The body at p with this heading (HybridAStarParams::heading_aware_body; NaN: any yaw): on
  // the ground grown by ground_heading_margin, in the air by body_margin at every yaw within
  // aerial_heading_tolerance of it.
  bool point_free(const Eigen::Vector3d& p, double yaw, Mode mode) {
    return clearance.free(p) || turned_free(p, yaw, mode);
  }
  // The second step of point_free(p, yaw, mode), where the any-yaw box is known to be blocked.
  bool turned_free(const Eigen::Vector3d& p, double yaw, Mode mode) const {
    const bool air = mode == Mode::Aerial;
    return clearance.free_turned(p, yaw, clearance.config().outside_is_blocked,
                                 air ? params.aerial_heading_tolerance : 0.0,
                                 air ? 0.0 : params.ground_heading_margin - params.body_margin);
  }

  // The ground-distance field for this search's goal (HybridAStarParams::ground_distance_heuristic):
  // cells are asked with the search's clearance half a cell narrower and every unknown cell free,
  // so the field never blocks a cell the search (or its unknown-free retry) could stand in.
  void build_ground_field(const Aabb& bounds) {
    const auto t0 = std::chrono::steady_clock::now();
    field_clearance.reset(*map, detail::GroundDistanceField::config_for(clearance.config(), map_res));
    field.build(field_clearance, bounds, map_res, ground_z, goal);
    stats->ground_field_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }

  // Drops the unknown_near_radius rule for the rest of this search.
  void unknown_is_free() {
    detail::BodyClearanceConfig cc = clearance.config();
    cc.unknown_box = cc.unknown_exempt = detail::BodyClearanceConfig{}.unknown_box;
    body_checks_before += clearance.evaluations();  // reset() restarts the count
    clearance.reset(*map, cc);
    unknown_near = false;
    stats->unknown_near_fallback = true;
  }

  // The accelerations a primitive of duration tau tries on one axis from speed v0: each sample of
  // `unit_set` * amax, except that one ending above vmax is replaced by the one ending at exactly
  // +-vmax (FP rejects it). With rejection the +-0.9 m/s velocity lattice of 0.6 s primitives
  // could never speed up from, say, 1.2 m/s (2.1 is over the limit), and flights cruised at the
  // speed the replanner happened to start from.
  void axis_accels(const std::vector<double>& unit_set, double v0, double tau, std::vector<double>& out) const {
    out.clear();
    for (double u : unit_set) {
      double a = u * amax;
      const double v1 = v0 + a * tau;
      if (std::abs(v1) > vmax) a = (std::copysign(vmax, v1) - v0) / tau;
      if (std::abs(a) > amax * (1.0 + 1e-9)) continue;
      bool seen = false;
      for (double b : out) seen = seen || std::abs(b - a) < 1e-9;
      if (!seen) out.push_back(a);
    }
  }

  // Collision check of a segment from its start (already known free) to its end, sampled at
  // most sample_spacing apart (the body margin absorbs the motion between samples).
  bool segment_free(const PathSegment& s) {
    if (s.duration <= 0.0) return true;
    const double len = length_bound(s);
    const int n = std::max(params.check_num, static_cast<int>(std::ceil(len / sample_spacing)));
    // The end first: most rejected primitives end inside an obstacle.
    if (!sample_free(s, s.duration)) return false;
    for (int k = 1; k < n; ++k)
      if (!sample_free(s, s.duration * k / n)) return false;
    return true;
  }

  // The body at local time tl of s: the any-yaw box (one cached lookup), and where that is
  // blocked, the box of the body at the segment's heading there (only next to obstacles); in
  // the air over a band of yaws around it, since the trajectory's yaw there turns at a limited
  // rate towards a point ahead (TrajectoryYawOptions) and the final check is made at that yaw.
  bool sample_free(const PathSegment& s, double tl) {
    const Eigen::Vector3d p = s.position(tl);
    if (point_free(p)) return true;
    return heading_aware && turned_free(p, s.evaluate(tl).yaw, s.mode);
  }

  // Heading continuity on the ground: while moving, the velocity heading may change at most
  // max_yaw_rate * dt (plus slack); at rest any change at turn_in_place_rate. yaw0 NaN = free.
  bool ground_heading_ok(const PathSegment& s, double yaw0) const {
    const double len = length_bound(s);
    const int n = std::max(params.check_num, static_cast<int>(std::ceil(len / (0.5 * map_res))));
    double last_yaw = yaw0, last_t = 0.0;
    for (int k = 1; k <= n; ++k) {
      const double t = s.duration * k / n;
      const PathSample q = s.evaluate(t);
      const double sp = q.v.head<2>().norm();
      if (sp <= params.stopped_speed) continue;
      const double y = std::atan2(q.v.y(), q.v.x());
      if (std::isfinite(last_yaw)) {
        const double rate = std::max(params.max_yaw_rate, params.turn_in_place_rate);
        if (std::abs(wrap_angle(y - last_yaw)) > rate * (t - last_t) + kHeadingSlack) return false;
      }
      last_yaw = y;
      last_t = t;
    }
    return true;
  }

  bool feasible(const PathSegment& s) const {
    const int n = std::max(params.check_num, 10);
    const double tol = 1e-6;
    for (int k = 0; k <= n; ++k) {
      const PathSample q = s.evaluate(s.duration * k / n);
      if ((q.v.cwiseAbs().array() > vmax * (1.0 + tol)).any()) return false;
      if ((q.a.cwiseAbs().array() > amax * (1.0 + tol)).any()) return false;
    }
    return true;
  }

  // ---- node table ----

  Key key_of(const Eigen::Vector3d& p, Mode mode, double t) const {
    Key k;
    k.x = static_cast<std::int32_t>(std::floor(p.x() / params.resolution + kCellBias));
    k.y = static_cast<std::int32_t>(std::floor(p.y() / params.resolution + kCellBias));
    k.z = static_cast<std::int32_t>(std::floor(p.z() / params.resolution + kCellBias));
    k.t = params.use_time_dimension ? detail::time_to_index(t, 0.0, params.time_resolution) : 0;
    k.mode = static_cast<std::int32_t>(mode);
    return k;
  }

  std::size_t slot_of(const Key& k) const {
    std::uint64_t h = mix(static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.x)) * 73856093ULL ^
                          static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.y)) * 19349663ULL ^
                          static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.z)) * 83492791ULL ^
                          (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.t)) << 40) ^
                          (static_cast<std::uint64_t>(k.mode) << 62));
    const std::size_t mask = table.size() - 1;
    std::size_t i = h & mask;
    while (table[i].gen == gen && !(table[i].key == k)) i = (i + 1) & mask;  // never full: 2x pool
    return i;
  }

  int find(const Key& k) const {
    const HashSlot& s = table[slot_of(k)];
    return s.gen == gen ? s.node : -1;
  }

  // A fresh node in the pool and the table; -1 when the pool is exhausted.
  int allocate(const Key& k) {
    if (used >= nodes.size()) {
      if (nodes.size() >= params.pool_size) {
        pool_full = true;
        return -1;
      }
      nodes.resize(std::min(params.pool_size, std::max<std::size_t>(kPoolGrowth, 2 * nodes.size())));
    }
    const int idx = static_cast<int>(used++);
    HashSlot& s = table[slot_of(k)];
    s.key = k;
    s.node = idx;
    s.gen = gen;
    nodes[static_cast<std::size_t>(idx)].key = k;
    return idx;
  }

  void push(int idx) {
    heap.emplace_back(nodes[static_cast<std::size_t>(idx)].f, idx);
    std::push_heap(heap.begin(), heap.end(), std::greater<>());
  }

  // ---- heuristic ----

  double heuristic(const Eigen::Vector3d& p, const Eigen::Vector3d& v, Mode mode) const {
    const double j = detail::obvp_cost(p, v, goal, Eigen::Vector3d::Zero(), rho_h, vmax).cost;
    double j_all = j, switches = 0.0;
    if (field.built()) {  // goal_mode is Ground
      const double fly = field.flight_distance(p);
      if (fly > 0.0) {
        // Outside the goal's ground component: `fly` (the distance to it) priced at flight
        // power, the rest of the straight line at the cheapest; a ground node takes off and
        // lands. More than a lower bound where the robot could drive towards that component
        // first: measured better than the strict bound (docs/plan-frontend.md).
        const double rest = std::max(0.0, (goal - p).head<2>().norm() - fly);
        j_all = std::max(j, (rho_air * fly + rho_h * rest) / vmax);
        if (mode == Mode::Ground)
          switches = params.energy.switch_energy(Mode::Ground, Mode::Aerial) +
                     params.energy.switch_energy(Mode::Aerial, Mode::Ground);
      } else if (mode == Mode::Ground) {
        const double d = field.distance(p);  // finite for any cell a ground node can stand in
        if (std::isfinite(d)) j_all = std::max(j, rho_h * d / vmax);  // d at top speed, cheapest power
      }
    }
    double h = lambda * (1.0 + params.tie_breaker) * j_all;
    if (!params.tabv_compat) {  // (the field, and so its switches, exist only without tabv_compat)
      if (mode != goal_mode) switches += params.energy.switch_energy(mode, goal_mode);
      h += params.w_energy * switches / params.energy.drive_power_w;
    }
    return h;
  }

  // ---- expansion ----

  PathSegment make_poly(const Node& from, Mode mode, const Eigen::Vector3d& c2, const Eigen::Vector3d& c3,
                        double T) const {
    PathSegment s;
    s.kind = SegmentKind::Polynomial;
    s.mode = mode;
    s.t0 = from.t;
    s.duration = T;
    s.p0 = from.p;
    s.v0 = from.v;
    s.c2 = c2;
    s.c3 = c3;
    s.yaw0 = std::isfinite(from.yaw) ? from.yaw : 0.0;
    return s;
  }

  PathSegment make_unicycle(const Eigen::Vector3d& p, double t0, double speed, double yaw, double a_lon,
                            double yaw_rate, double T) const {
    PathSegment s;
    s.kind = SegmentKind::Unicycle;
    s.mode = Mode::Ground;
    s.t0 = t0;
    s.duration = T;
    s.p0 = p;
    s.v0 = Eigen::Vector3d(speed * std::cos(yaw), speed * std::sin(yaw), 0.0);
    s.speed0 = speed;
    s.accel_lon = a_lon;
    s.yaw0 = yaw;
    s.yaw_rate = yaw_rate;
    return s;
  }

  // Tries one child of node `cur` reached by `prim`; returns false only when the pool ran out.
  bool try_child(int cur_idx, const Prim& prim, Mode child_mode) {
    const Node& cur = nodes[static_cast<std::size_t>(cur_idx)];
    const PathSegment& last = prim.seg[prim.count - 1];
    PathSample end = last.end();
    double child_yaw = kNaN;
    if (child_mode == Mode::Ground) {
      end.p.z() = ground_z;
      end.v.z() = 0.0;
      if (last.kind == SegmentKind::Unicycle) {
        child_yaw = wrap_angle(last.yaw0 + last.yaw_rate * last.duration);
      } else if (end.v.head<2>().norm() > params.stopped_speed) {
        child_yaw = std::atan2(end.v.y(), end.v.x());
      }
      if (end.v.head<2>().norm() > vmax * (1.0 + 1e-9)) return true;
    } else {
      if ((end.v.cwiseAbs().array() > vmax * (1.0 + 1e-9)).any()) return true;
    }
    const double duration = prim.seg[0].duration + (prim.count > 1 ? prim.seg[1].duration : 0.0);
    const double t_child = cur.t + duration;
    const Key key = key_of(end.p, child_mode, t_child);
    if (key == cur.key) return true;  // same voxel as the parent (FP)
    int existing = find(key);
    if (existing >= 0 && nodes[static_cast<std::size_t>(existing)].state == NodeState::Closed) return true;

    double effort = 0.0;
    for (int i = 0; i < prim.count; ++i)
      effort += prim.seg[i].kind == SegmentKind::Unicycle ? unicycle_effort(prim.seg[i]) : poly_effort(prim.seg[i]);
    const detail::EdgeCost ec = detail::edge_cost(params, cur.g, cur.pen, cur.mode, child_mode,
                                                  end.p.z() - ground_z, effort, duration);
    // Lazy collision checking: a child that lands in an empty voxel is queued unchecked and
    // checked when popped (most children are never popped). When it competes with a node
    // already in the voxel both are checked first, so the search keeps exactly the nodes an
    // eager check would keep.
    bool verified = false;
    if (existing >= 0 && nodes[static_cast<std::size_t>(existing)].state == NodeState::Open) {
      if (!verify(existing)) {
        existing_dead(existing);
      } else {
        if (ec.g >= nodes[static_cast<std::size_t>(existing)].g - 1e-12) return true;
      }
    }
    if (existing >= 0 && nodes[static_cast<std::size_t>(existing)].state == NodeState::Open) {
      if (!prim_free(prim, child_mode, end.p)) return true;
      verified = true;
    } else if (!params.lazy_collision_check) {
      if (!prim_free(prim, child_mode, end.p)) return true;
      verified = true;
    } else if (!point_free(end.p, end.yaw, last.mode)) {
      return true;  // one lookup rejects most colliding primitives
    }

    int idx = existing;
    if (idx < 0) {
      idx = allocate(key);
      if (idx < 0) return false;
    }
    Node& n = nodes[static_cast<std::size_t>(idx)];
    n.p = end.p;
    n.v = end.v;
    n.yaw = child_yaw;
    n.t = t_child;
    n.g = ec.g;
    n.pen = ec.penalty;
    n.f = ec.g + heuristic(end.p, end.v, child_mode);
    n.parent = cur_idx;
    n.mode = child_mode;
    n.state = NodeState::Open;
    n.verified = verified;
    n.prim = prim;
    push(idx);
    return true;
  }

  static double last_sample_yaw(const Prim& prim) { return prim.seg[prim.count - 1].end().yaw; }

  bool prim_free(const Prim& prim, Mode child_mode, const Eigen::Vector3d& end_p) {
    for (int i = 0; i < prim.count; ++i)
      if (!segment_free(prim.seg[i])) return false;
    if (child_mode != Mode::Ground) return true;
    const Mode end_mode = prim.seg[prim.count - 1].mode;
    // The end's heading is evaluated only where the any-yaw box is blocked.
    const bool fits =
        point_free(end_p) || (heading_aware && turned_free(end_p, last_sample_yaw(prim), end_mode));
    return fits && (end_mode != Mode::Aerial || touchdown_seen(end_p));
  }

  // A landing within unknown_near_radius of the start needs its touchdown seen: no Unknown cell
  // in the box the driving body covers there. A forward camera never sees the floor just below
  // the robot, and the unknown-free fallback once descended onto an obstacle there (corridor
  // seed 87). Farther touchdowns lie ahead, where the camera looks before the robot arrives.
  bool touchdown_seen(const Eigen::Vector3d& p) const {
    if (!params.landing_needs_seen_floor || params.unknown_near_radius <= 0.0 ||
        (p - start_p).head<2>().cwiseAbs().maxCoeff() > params.unknown_near_radius)
      return true;
    return clearance.seen(p);
  }

  // Collision-checks an unverified node's primitive (once); false when it collides.
  bool verify(int idx) {
    Node& n = nodes[static_cast<std::size_t>(idx)];
    if (n.verified) return true;
    if (n.parent < 0 || n.prim.count == 0) {
      n.verified = true;
      return true;
    }
    ++stats->lazy_checks;
    if (!prim_free(n.prim, n.mode, n.p)) return false;
    n.verified = true;
    return true;
  }

  // A node whose primitive collides: its voxel is free again for other parents.
  void existing_dead(int idx) {
    Node& n = nodes[static_cast<std::size_t>(idx)];
    n.state = NodeState::Dead;
    n.verified = true;
    ++stats->lazy_rejected;
  }

  bool expand_ground(int cur_idx) {
    const Node cur = nodes[static_cast<std::size_t>(cur_idx)];  // copy: the pool is not resized, but be safe
    const double speed = cur.v.head<2>().norm();
    const double tau0 = params.max_tau * tau_scale;
    const int nd = params.duration_samples;
    Prim prim;
    // Driving: (longitudinal acceleration, yaw rate) about the current heading.
    if (std::isfinite(cur.yaw)) {
      for (int d = 1; d <= nd; ++d) {
        const double tau = tau0 * d / nd;
        axis_accels(ground_accel_set, speed, tau, acc_x);
        for (double a_lon : acc_x) {  // axis_accels keeps the end speed within vmax
          const double s_end = speed + a_lon * tau;
          const double s_max = std::max(speed, s_end);
          for (double w : yaw_rate_set) {
            if (std::hypot(a_lon, s_max * w) > amax * (1.0 + 1e-9)) continue;  // |a| within the limit
            prim.count = 1;
            prim.seg[0] = make_unicycle(cur.p, cur.t, speed, cur.yaw, a_lon, w, tau);
            if (!try_child(cur_idx, prim, Mode::Ground)) return false;
          }
        }
      }
    }
    // At rest: turn in place to another heading, then drive off (free heading: no turn time).
    if (speed <= params.stopped_speed) {
      const int nh = params.turn_in_place_headings;
      const bool free_yaw = !std::isfinite(cur.yaw);
      for (int k = free_yaw ? 0 : 1; k < nh; ++k) {
        const double target = free_yaw ? wrap_angle(2.0 * kPi * k / nh) : wrap_angle(cur.yaw + 2.0 * kPi * k / nh);
        const double turn = free_yaw ? 0.0 : wrap_angle(target - cur.yaw);
        const double t_turn = std::abs(turn) / params.turn_in_place_rate;
        for (int d = 1; d <= nd; ++d) {
          const double tau = tau0 * d / nd;
          axis_accels(ground_accel_set, 0.0, tau, acc_x);
          for (double a_lon : acc_x) {
            if (a_lon <= 0.0) continue;
            const double s_end = a_lon * tau;
            for (double w : yaw_rate_set) {
              if (std::hypot(a_lon, s_end * w) > amax * (1.0 + 1e-9)) continue;
              int c = 0;
              if (t_turn > 0.0) {
                prim.seg[c++] = make_unicycle(cur.p, cur.t, 0.0, cur.yaw, 0.0, turn > 0 ? params.turn_in_place_rate
                                                                                        : -params.turn_in_place_rate,
                                              t_turn);
              }
              prim.seg[c++] = make_unicycle(cur.p, cur.t + t_turn, 0.0, target, a_lon, w, tau);
              prim.count = c;
              if (!try_child(cur_idx, prim, Mode::Ground)) return false;
            }
          }
        }
      }
    }
    // Take-off: upward acceleration, any horizontal acceleration.
    if (params.allow_flight) {
      for (int d = 1; d <= nd; ++d) {
        const double tau = tau0 * d / nd;
        axis_accels(takeoff_set, cur.v.x(), tau, acc_x);
        axis_accels(takeoff_set, cur.v.y(), tau, acc_y);
        axis_accels(accel_set, 0.0, tau, acc_z);
        for (double az : acc_z) {
          if (az <= 0.0) continue;
          for (double ay : acc_y)
            for (double ax : acc_x) {
              prim.count = 1;
              prim.seg[0] = make_poly(cur, Mode::Aerial, 0.5 * Eigen::Vector3d(ax, ay, az),
                                      Eigen::Vector3d::Zero(), tau);
              if (!try_child(cur_idx, prim, Mode::Aerial)) return false;
            }
        }
      }
    }
    return true;
  }

  bool expand_aerial(int cur_idx, bool root, const Eigen::Vector3d& start_acc) {
    const Node cur = nodes[static_cast<std::size_t>(cur_idx)];
    const double tau0 = params.max_tau * tau_scale;
    const int nd = params.duration_samples;
    Prim prim;
    prim.count = 1;
    if (root && params.init_expansion && start_acc.norm() > 1e-6) {
      // FP "init" expansion: keep the current acceleration for a range of durations.
      const Eigen::Vector3d u = start_acc.cwiseMax(-amax).cwiseMin(amax);
      for (int k = 1; k <= params.init_duration_samples; ++k) {
        const double tau = params.init_max_tau * k / params.init_duration_samples;
        prim.seg[0] = make_poly(cur, Mode::Aerial, 0.5 * u, Eigen::Vector3d::Zero(), tau);
        if (!try_child(cur_idx, prim, Mode::Aerial)) return false;
      }
    }
    for (int d = 1; d <= nd; ++d) {
      const double tau = tau0 * d / nd;
      axis_accels(accel_set, cur.v.x(), tau, acc_x);
      axis_accels(accel_set, cur.v.y(), tau, acc_y);
      axis_accels(accel_set, cur.v.z(), tau, acc_z);
      for (double az : acc_z)
        for (double ay : acc_y)
          for (double ax : acc_x) {
            prim.seg[0] = make_poly(cur, Mode::Aerial, 0.5 * Eigen::Vector3d(ax, ay, az),
                                    Eigen::Vector3d::Zero(), tau);
            if (!try_child(cur_idx, prim, Mode::Aerial)) return false;
          }
    }
    // Landing: a cubic in z to the floor with vz = 0 at touch-down, constant horizontal
    // acceleration; only from low nodes and only where the body fits on the floor.
    const double height = cur.p.z() - ground_z;
    if (height <= params.landing_max_height) {
      // Durations k * max_tau (k = 1..6); the two shortest within the acceleration limit.
      int tried = 0;
      for (int m = 1; m <= 6 && tried < 2; ++m) {
        const double T = tau0 * m;
        const double dz = -height - cur.v.z() * T;
        const double dv = -cur.v.z();
        const double c2z = 3.0 * dz / (T * T) - dv / T;
        const double c3z = (-2.0 * dz + dv * T) / (T * T * T);
        if (std::abs(2.0 * c2z) > amax * (1.0 + 1e-9) || std::abs(2.0 * c2z + 6.0 * c3z * T) > amax * (1.0 + 1e-9))
          continue;
        ++tried;
        axis_accels(accel_set, cur.v.x(), T, acc_x);
        axis_accels(accel_set, cur.v.y(), T, acc_y);
        for (double ay : acc_y)
          for (double ax : acc_x) {
            const Eigen::Vector3d c2(0.5 * ax, 0.5 * ay, c2z);
            prim.seg[0] = make_poly(cur, Mode::Aerial, c2, Eigen::Vector3d(0.0, 0.0, c3z), T);
            if (!try_child(cur_idx, prim, Mode::Ground)) return false;
          }
      }
    }
    return true;
  }

  // ---- one-shot ----

  bool try_shot(const Node& cur, PathSegment& shot) {
    Eigen::Vector3d target = goal;
    const detail::ObvpCost ob = detail::obvp_cost(cur.p, cur.v, target, Eigen::Vector3d::Zero(), rho_h, vmax);
    const double t_min = std::max(ob.duration, 1e-3);
    for (double scale : {1.0, 1.5, 2.0, 3.0}) {
      const double T = t_min * scale;
      Eigen::Vector3d c2, c3;
      detail::cubic_coefficients(cur.p, cur.v, target, Eigen::Vector3d::Zero(), T, c2, c3);
      if (goal_mode == Mode::Ground) {  // stays on the floor exactly
        c2.z() = 0.0;
        c3.z() = 0.0;
      }
      shot = make_poly(cur, goal_mode, c2, c3, T);
      if (params.shot_check_feasibility && !feasible(shot)) continue;
      if (goal_mode == Mode::Ground && !ground_heading_ok(shot, cur.yaw)) continue;
      if (!segment_free(shot)) continue;
      return true;
    }
    return false;
  }

  // ---- result ----

  void build_path(int end_idx, const PathSegment* shot, SearchResult& out) {
    std::vector<int> chain;
    for (int i = end_idx; i >= 0; i = nodes[static_cast<std::size_t>(i)].parent) chain.push_back(i);
    std::reverse(chain.begin(), chain.end());
    out.segments.clear();
    for (std::size_t k = 1; k < chain.size(); ++k) {
      const Prim& pr = nodes[static_cast<std::size_t>(chain[k])].prim;
      for (int i = 0; i < pr.count; ++i) out.segments.push_back(pr.seg[i]);
    }
    if (shot) out.segments.push_back(*shot);
    out.path.clear();
    const Node& root = nodes[static_cast<std::size_t>(chain.front())];
    PathSample s0;
    s0.t = 0.0;
    s0.p = root.p;
    s0.v = root.v;
    s0.mode = root.mode;
    s0.yaw = std::isfinite(root.yaw) ? root.yaw : 0.0;
    out.path.push_back(s0);
    // Each sample is the END of its own segment (Fast-Planner#185 took the end velocity of the
    // root node when there was no shot).
    for (const PathSegment& s : out.segments) {
      PathSample e = s.end();
      out.path.push_back(e);
    }
    // Node modes: a landing segment is flown but ends on the ground.
    std::size_t seg_i = 0;
    for (std::size_t k = 1; k < chain.size(); ++k) {
      const Node& n = nodes[static_cast<std::size_t>(chain[k])];
      seg_i += static_cast<std::size_t>(n.prim.count);
      out.path[seg_i].mode = n.mode;
      if (n.mode == Mode::Ground) out.path[seg_i].p.z() = ground_z;
    }
    out.stats.best_cost = nodes[static_cast<std::size_t>(end_idx)].g;
    if (shot) {
      out.stats.best_cost += poly_effort(*shot) + params.w_time * shot->duration;
      if (!params.tabv_compat)
        out.stats.best_cost += params.w_energy * params.energy.segment_energy(shot->mode, shot->duration) /
                               params.energy.drive_power_w;
    }
    out.stats.shot = shot != nullptr;
    out.stats.energy = energy_breakdown(params.energy, out.sample(0.05));
    out.stats.energy_j = out.stats.energy.total_j();
  }

  SearchResult finish(SearchResult r, std::chrono::steady_clock::time_point t0) {
    r.stats.nodes_allocated = used;
    r.stats.body_checks = body_checks_before + clearance.evaluations();
    r.stats.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }


  SearchResult search(const PlanningProblem& pb, const Termination& term_in) {
    const auto t_start = std::chrono::steady_clock::now();
    SearchResult res;
    stats = &res.stats;
    auto done = [&](PlanStatus st, std::string msg) {
      res.status = st;
      res.message = std::move(msg);
      res.path.clear();
      res.segments.clear();
      return finish(std::move(res), t_start);
    };
    if (Status s = pb.validate(); !s) return done(PlanStatus::InvalidInput, s.message());
    const Termination term = term_in.tightened(params.max_search_time_ms);

    map = pb.map;
    map_res = map->resolution();
    ground_z = params.floor_height + pb.body.half_height();
    vmax = pb.limits.max_vel;
    amax = pb.limits.max_acc;
    rho_h = params.tabv_compat ? params.w_time : params.w_time + params.w_energy;  // ground power is the cheapest
    rho_air = params.w_time + params.w_energy * params.energy.relative_power(Mode::Aerial);
    used = 0;
    pool_full = false;
    heap.clear();
    lambda = params.lambda_heu;
    res.stats.lambda_heu = lambda;

    // Body clearance (see point_free).
    {
      body_reach = detail::body_reach(pb.body, params.body_margin);
      sample_spacing = std::clamp(params.body_margin, 0.01, 0.5 * map_res);
    }
    const Aabb b = map->bounds();
    if (!b.min.allFinite() || !b.max.allFinite())
      return done(PlanStatus::InvalidInput, "map bounds are not finite");
    {
      detail::BodyClearanceConfig cc;
      cc.reach = body_reach;
      cc.ground_z = ground_z;
      cc.floor_height = params.floor_height;
      cc.inflation_cells = params.map_inflation_cells;
      cc.unknown_is_occupied = params.unknown_is_occupied;
      cc.outside_is_blocked = true;
      cc.predictions = params.predictions;
      if (params.heading_aware_body) cc.yaw_half_extents = detail::body_half_extents(pb.body, params.body_margin);
      heading_aware = (cc.yaw_half_extents.array() > 0.0).all();
      if (params.unknown_near_radius > 0.0 && !params.unknown_is_occupied) {
        const Eigen::Vector3d r(params.unknown_near_radius, params.unknown_near_radius, 0.0);
        cc.unknown_box.min = pb.start.p - r;
        cc.unknown_box.max = pb.start.p + r;
        // Above every cell a driving body meets, or from the floor up.
        cc.unknown_box.min.z() = params.unknown_near_at_ground
                                     ? params.floor_height
                                     : (std::floor((ground_z + body_reach.z()) / map_res + 1e-9) + 1.0) * map_res;
        cc.unknown_box.max.z() = std::numeric_limits<double>::infinity();
        if (pb.start.mode == Mode::Aerial && !params.unknown_near_below_in_flight)  // from the start's height up
          cc.unknown_box.min.z() = std::max(cc.unknown_box.min.z(), pb.start.p.z() - body_reach.z());
        const Eigen::Vector3d half_cell = Eigen::Vector3d::Constant(0.5 * map_res);
        cc.unknown_exempt.min = pb.start.p - body_reach - half_cell;
        cc.unknown_exempt.max = pb.start.p + body_reach + half_cell;
      }
      clearance.reset(*map, cc);
      // Without an unseen cell in the box the rule cannot block: no fallback search either.
      unknown_near = clearance.box_has_unknown();
      body_checks_before = 0;
    }

    // Start.
    State st = pb.start;
    const GroundJudge judge{ground_z, params.ground_judge, params.ground_hysteresis};
    double start_yaw = kNaN;
    if (st.mode == Mode::Ground) {
      if (std::abs(st.p.z() - ground_z) > params.ground_judge) {
        std::ostringstream m;
        m << "start.mode is Ground but start.p.z = " << st.p.z() << " is not within ground_judge of the ground height "
          << ground_z;
        return done(PlanStatus::InvalidInput, m.str());
      }
      st.p.z() = ground_z;
      st.v.z() = 0.0;
      if (st.v.head<2>().norm() > params.stopped_speed) start_yaw = std::atan2(st.v.y(), st.v.x());
      else if (st.yaw) start_yaw = wrap_angle(*st.yaw);
    } else {
      if (!params.allow_flight)
        return done(PlanStatus::InvalidInput, "start.mode is Aerial but allow_flight is false");
      if (st.v.head<2>().norm() > 1e-3) start_yaw = std::atan2(st.v.y(), st.v.x());
      else if (st.yaw) start_yaw = wrap_angle(*st.yaw);
    }
    // Goal.
    goal = pb.goal.p;
    goal_tol = pb.goal.tolerance;
    goal_mode = pb.goal.mode ? *pb.goal.mode : judge.classify(goal.z());
    if (goal_mode == Mode::Ground) {
      if (goal.z() > ground_z + params.ground_judge + 1e-9) {
        std::ostringstream m;
        m << "goal.mode is Ground but goal.p.z = " << goal.z() << " is above ground height + ground_judge";
        return done(PlanStatus::InvalidInput, m.str());
      }
      goal.z() = ground_z;  // snap (2D nav goals have z = 0)
    } else if (!params.allow_flight) {
      return done(PlanStatus::InvalidInput, "goal is Aerial but allow_flight is false");
    }
    start_p = st.p;
    tau_scale = 1.0;
    // Nodes outside the map's bounds do not fit, so a horizon ring that lies outside them (a
    // 7.5 m horizon in a 12.8 m window centred on the robot, the goal beyond it) can only be
    // reached sideways or backwards: the search then explored the whole window (25-30k
    // expansions, 1-2 s) and ended outside the corridor it was in. The horizon therefore ends
    // where the line to the goal leaves the bounds (less the body's reach and kHorizonMargin),
    // and at least 1 m, so that a start at the edge still plans a step.
    horizon = std::min(params.horizon, std::max(1.0, exit_distance(b, st.p, goal)));
    res.stats.horizon = horizon;
    start_goal_distance = (goal - st.p).norm();
    goal_beyond_horizon = start_goal_distance > horizon;

    // Any yaw at the start: a start only its heading admits is StartInCollision too, so the
    // replanner clears the box around the robot for the front end and the back end alike (its
    // escape; the back end's configuration space has no yaw).
    if (!point_free(st.p))
      return done(PlanStatus::StartInCollision, "the robot body at the start overlaps the inflated map");
    if (b.contains(goal) && !point_free(goal)) {
      if (unknown_near) unknown_is_free();  // a goal in unseen space near the start
      if (!point_free(goal))
        return done(PlanStatus::GoalInCollision, "the robot body at the goal overlaps the inflated map");
    }

    // Root. A fresh search (pool, table and open set emptied) at the current weight.
    int root = -1;
    auto seed_root = [&]() {
      if (++gen == 0) {  // wrapped: stale stamps could alias
        for (auto& slot : table) slot.gen = 0;
        gen = 1;
      }
      used = 0;
      heap.clear();
      root = allocate(key_of(st.p, st.mode, 0.0));
      if (root < 0) return false;
      Node& n = nodes[static_cast<std::size_t>(root)];
      n.p = st.p;
      n.v = st.v;
      n.yaw = start_yaw;
      n.t = 0.0;
      n.parent = -1;
      n.mode = st.mode;
      n.state = NodeState::Open;
      n.verified = true;
      n.prim.count = 0;
      const detail::EdgeCost ec = detail::edge_cost(params, 0.0, 0.0, st.mode, st.mode, st.p.z() - ground_z, 0.0, 0.0);
      n.g = ec.g;
      n.pen = ec.penalty;
      n.f = n.g + heuristic(n.p, n.v, n.mode);
      push(root);
      return true;
    };
    if (!seed_root()) return done(PlanStatus::PoolExhausted, "node pool exhausted (pool_size)");
    field.clear();
    const bool field_wanted = params.ground_distance_heuristic && !params.tabv_compat && goal_mode == Mode::Ground;
    std::size_t phase_expansions = 0;  // expansions before this retry (boxed in / unknown free)
    std::size_t next_escalation = params.escalation_expansions;

    while (true) {
      if (term.expired()) {
        const bool c = term.cancelled();
        return done(c ? PlanStatus::Cancelled : PlanStatus::Timeout,
                           c ? "cancelled" : "deadline passed before a path was found");
      }
      if (heap.empty()) {
        // Boxed in: obstacles closer than the lattice's smallest step (0.27 m from rest with
        // 0.6 s primitives), e.g. after an emergency stop in a pocket. Once more with primitives
        // of half the duration (a quarter of the step), before giving up.
        if (tau_scale == 1.0 && stats->expansions - phase_expansions < params.boxed_in_expansions) {
          tau_scale = 0.5;
          stats->boxed_in_retry = true;
          phase_expansions = stats->expansions;
          if (!seed_root()) return done(PlanStatus::PoolExhausted, "node pool exhausted (pool_size)");
          continue;
        }
        // No path through seen space near the start: search again with unknown free (EGO).
        if (unknown_near) {
          unknown_is_free();
          tau_scale = 1.0;
          phase_expansions = stats->expansions;
          if (!seed_root()) return done(PlanStatus::PoolExhausted, "node pool exhausted (pool_size)");
          continue;
        }
        return done(PlanStatus::GoalUnreachable, "open set empty: the goal cannot be reached");
      }
      std::pop_heap(heap.begin(), heap.end(), std::greater<>());
      const auto [f, idx] = heap.back();
      heap.pop_back();
      Node& cur = nodes[static_cast<std::size_t>(idx)];
      if (cur.state != NodeState::Open || f != cur.f) continue;  // stale heap entry
      if (!verify(idx)) {
        existing_dead(idx);
        continue;
      }
      if (field_wanted && !field.built() && stats->expansions >= params.ground_field_expansions) {
        // Not an easy search: bound the ground nodes' heuristic by the driving distance around
        // the obstacles, and re-key the open set with it (the closed nodes stay closed).
        build_ground_field(b);
        heap.push_back({f, idx});  // cur is still open
        for (auto& [key, i] : heap) {
          Node& n = nodes[static_cast<std::size_t>(i)];
          if (n.state == NodeState::Open && key == n.f) key = n.f = n.g + heuristic(n.p, n.v, n.mode);
        }
        std::make_heap(heap.begin(), heap.end(), std::greater<>());
        continue;
      }
      if (next_escalation > 0 && stats->expansions >= next_escalation && lambda < params.max_lambda_heu) {
        // Too hard for this weight: search again, greedier (the nodes so far hold the search in
        // whatever basin trapped it, so they are dropped).
        lambda = std::min(lambda * params.escalation_factor, params.max_lambda_heu);
        stats->lambda_heu = lambda;
        ++stats->escalations;
        next_escalation = stats->expansions + params.escalation_expansions;
        if (!seed_root()) return done(PlanStatus::PoolExhausted, "node pool exhausted (pool_size)");
        continue;
      }
      cur.state = NodeState::Closed;
      ++stats->expansions;

      if (cur.mode == goal_mode) {
        if ((cur.p - goal).norm() <= goal_tol && cur.v.norm() <= params.stopped_speed) {
          res.status = PlanStatus::Success;
          res.message = "reached the goal";
          build_path(idx, nullptr, res);
          return finish(std::move(res), t_start);
        }
        if ((cur.p - goal).lpNorm<Eigen::Infinity>() <= params.near_end_distance) {
          PathSegment shot;
          if (try_shot(cur, shot)) {
            res.status = PlanStatus::Success;
            res.message = "reached the goal (one-shot)";
            build_path(idx, &shot, res);
            return finish(std::move(res), t_start);
          }
        }
      }
      if (goal_beyond_horizon && (cur.p - start_p).norm() >= horizon &&
          (!params.horizon_towards_goal || (goal - cur.p).norm() <= start_goal_distance - kHorizonProgress * horizon)) {
        res.status = PlanStatus::ApproximateSuccess;
        res.message = "reached the planning horizon";
        res.stats.reached_horizon = true;
        build_path(idx, nullptr, res);
        return finish(std::move(res), t_start);
      }
      const bool ok = cur.mode == Mode::Ground ? expand_ground(idx) : expand_aerial(idx, idx == root, pb.start.a);
      if (!ok) {
        std::ostringstream m;
        m << "node pool exhausted after " << stats->expansions << " expansions (pool_size " << params.pool_size << ")";
        return done(PlanStatus::PoolExhausted, m.str());
      }
    }
  }
};

HybridAStar::HybridAStar(const HybridAStarParams& params) {
  if (Status s = params.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "HybridAStarParams");
  impl_ = std::make_unique<Impl>(params);
}
HybridAStar::~HybridAStar() = default;
HybridAStar::HybridAStar(HybridAStar&&) noexcept = default;
HybridAStar& HybridAStar::operator=(HybridAStar&&) noexcept = default;

const HybridAStarParams& HybridAStar::params() const { return impl_->params; }

detail::BodyClearance& HybridAStar::clearance() { return impl_->clearance; }

SearchResult HybridAStar::search(const PlanningProblem& problem, const Termination& termination) {
  return impl_->search(problem, termination);
}

}  // namespace henav::plan
