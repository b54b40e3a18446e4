// Shared pieces of the baselines: parameter checks, the ESDF optimiser's cost terms, body and
// floor helpers, the polyline time-parameterisation.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "baseline_common.hpp"
#include "henav/plan/baselines.hpp"

namespace henav::plan {
namespace {

bool finite_pos(double v) { return std::isfinite(v) && v > 0.0; }
bool finite_nonneg(double v) { return std::isfinite(v) && v >= 0.0; }

Status check_judge(const char* owner, const GroundJudge& j) {
  if (!finite_pos(j.threshold)) return Status::failure(std::string(owner) + ".ground_judge.threshold must be finite and > 0");
  if (!(finite_nonneg(j.hysteresis) && j.hysteresis < j.threshold))
    return Status::failure(std::string(owner) + ".ground_judge.hysteresis must be in [0, threshold)");
  return Status::ok();
}

Status check_yaw(const char* owner, const TrajectoryYawOptions& y) {
  if (!(finite_nonneg(y.stopped_speed) && finite_nonneg(y.look_ahead_s) && finite_nonneg(y.min_look_ahead_m) &&
        finite_pos(y.max_aerial_yaw_rate)))
    return Status::failure(std::string(owner) + ".yaw: speeds and distances must be >= 0, the rate > 0");
  return Status::ok();
}

}  // namespace

Status BaselineBodyParams::validate(const char* owner) const {
  if (!finite_nonneg(body_margin)) return Status::failure(std::string(owner) + ".body.body_margin must be finite and >= 0");
  if (map_inflation_cells < 0) return Status::failure(std::string(owner) + ".body.map_inflation_cells must be >= 0");
  if (!finite_nonneg(collision_check_dt))
    return Status::failure(std::string(owner) + ".body.collision_check_dt must be finite and >= 0");
  return Status::ok();
}

EgoPlannerParams::EgoPlannerParams() { optimizer.astar.aerial_penalty = 0.0; }

Status EgoPlannerParams::validate() const {
  const char* o = "EgoPlannerParams";
  if (Status s = optimizer.validate(); !s) return Status::failure(std::string(o) + ".optimizer: " + s.message());
  if (!(std::isfinite(flight_height) && flight_height > floor_height))
    return Status::failure("EgoPlannerParams.flight_height must be finite and above floor_height");
  if (!finite_pos(climb_slope)) return Status::failure("EgoPlannerParams.climb_slope must be finite and > 0");
  if (!finite_nonneg(start_relax_radius)) return Status::failure("EgoPlannerParams.start_relax_radius must be finite and >= 0");
  if (min_samples < 2) return Status::failure("EgoPlannerParams.min_samples must be >= 2");
  if (!std::isfinite(floor_height)) return Status::failure("EgoPlannerParams.floor_height must be finite");
  if (Status s = body.validate(o); !s) return s;
  return check_yaw(o, yaw);
}

EsdfPlannerParams::EsdfPlannerParams() {
  front_end.tabv_compat = true;
  front_end.lambda_heu = 3.0;  // TABV
  front_end.horizon = 5.0;     // TABV
  // TABV's search (Fast-Planner's): unknown is free everywhere, any node on the horizon ring ends it.
  front_end.unknown_near_radius = 0.0;
  front_end.horizon_towards_goal = false;
  front_end.heading_aware_body = false;  // TABV checks a yaw-free robot
}

Status EsdfPlannerParams::validate() const {
  const char* o = "EsdfPlannerParams";
  if (Status s = front_end.validate(); !s) return Status::failure(std::string(o) + ".front_end: " + s.message());
  if (Status s = esdf.validate(); !s) return Status::failure(std::string(o) + ".esdf: " + s.message());
  if (!(std::isfinite(esdf_floor) && std::isfinite(esdf_ceiling) && esdf_ceiling > esdf_floor))
    return Status::failure("EsdfPlannerParams.esdf_ceiling must be finite and above esdf_floor");
  if (!std::isfinite(esdf_region_margin)) return Status::failure("EsdfPlannerParams.esdf_region_margin must be finite");
  if (!finite_pos(control_point_distance))
    return Status::failure("EsdfPlannerParams.control_point_distance must be finite and > 0");
  if (min_segments < 1) return Status::failure("EsdfPlannerParams.min_segments must be >= 1");
  for (double w : {lambda_smooth, lambda_distance, lambda_feasibility, lambda_endpoint, lambda_curvature})
    if (!finite_nonneg(w)) return Status::failure("EsdfPlannerParams.lambda_*: weights must be finite and >= 0");
  if (!finite_pos(dist0)) return Status::failure("EsdfPlannerParams.dist0 must be finite and > 0");
  if (!finite_pos(kappa_max)) return Status::failure("EsdfPlannerParams.kappa_max must be finite and > 0");
  if (max_evaluations < 1) return Status::failure("EsdfPlannerParams.max_evaluations must be >= 1");
  if (!finite_nonneg(max_time_ms)) return Status::failure("EsdfPlannerParams.max_time_ms must be finite and >= 0");
  if (!finite_nonneg(xtol_rel)) return Status::failure("EsdfPlannerParams.xtol_rel must be finite and >= 0");
  if (!finite_pos(variable_box)) return Status::failure("EsdfPlannerParams.variable_box must be finite and > 0");
  if (max_reallocations < 0) return Status::failure("EsdfPlannerParams.max_reallocations must be >= 0");
  if (!finite_nonneg(feasibility_tolerance))
    return Status::failure("EsdfPlannerParams.feasibility_tolerance must be finite and >= 0");
  if (Status s = check_judge(o, ground_judge); !s) return s;
  if (Status s = body.validate(o); !s) return s;
  return check_yaw(o, yaw);
}

Status AstarPlannerParams::validate() const {
  const char* o = "AstarPlannerParams";
  if (!finite_pos(step)) return Status::failure("AstarPlannerParams.step must be finite and > 0");
  if (!(finite_nonneg(aerial_weight) && finite_nonneg(aerial_penalty)))
    return Status::failure("AstarPlannerParams.aerial_weight and aerial_penalty must be finite and >= 0");
  if (!finite_pos(barrier_max)) return Status::failure("AstarPlannerParams.barrier_max must be finite and > 0");
  if (!(std::isfinite(tie_breaker) && tie_breaker >= 1.0))
    return Status::failure("AstarPlannerParams.tie_breaker must be finite and >= 1");
  if (!finite_nonneg(margin)) return Status::failure("AstarPlannerParams.margin must be finite and >= 0");
  if (max_nodes < 8) return Status::failure("AstarPlannerParams.max_nodes must be >= 8");
  if (!finite_nonneg(max_search_ms)) return Status::failure("AstarPlannerParams.max_search_ms must be finite and >= 0");
  if (!(finite_nonneg(clearance) && finite_nonneg(corner_speed_change)))
    return Status::failure("AstarPlannerParams.clearance and corner_speed_change must be finite and >= 0");
  if (!(finite_pos(cruise_speed) && cruise_speed <= 1.0))
    return Status::failure("AstarPlannerParams.cruise_speed must be in (0, 1]");
  if (!(finite_pos(accel) && accel <= 1.0)) return Status::failure("AstarPlannerParams.accel must be in (0, 1]");
  if (!finite_nonneg(feasibility_tolerance))
    return Status::failure("AstarPlannerParams.feasibility_tolerance must be finite and >= 0");
  if (max_refits < 1) return Status::failure("AstarPlannerParams.max_refits must be >= 1");
  if (!finite_nonneg(start_relax_radius))
    return Status::failure("AstarPlannerParams.start_relax_radius must be finite and >= 0");
  if (!std::isfinite(floor_height)) return Status::failure("AstarPlannerParams.floor_height must be finite");
  if (Status s = check_judge(o, ground_judge); !s) return s;
  if (Status s = body.validate(o); !s) return s;
  return check_yaw(o, yaw);
}

// ---- cost terms ------------------------------------------------------------------------------

double EsdfDistanceCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  if (esdf_ == nullptr || esdf_->empty()) return 0.0;
  double J = 0.0;
  Eigen::Vector3d g;
  for (Eigen::Index i = context().order; i < q.cols(); ++i) {
    const double d = esdf_->distance_and_gradient(q.col(i), &g);
    if (d >= dist0_) continue;
    const double e = d - dist0_;
    J += e * e;
    grad.col(i) += scale * 2.0 * e * g;
  }
  return J;
}

double SquaredFeasibilityCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  const CostContext& c = context();
  const double ts = c.dt, vm2 = c.max_vel * c.max_vel, am2 = c.max_acc * c.max_acc;
  double J = 0.0;
  const Eigen::Index n = q.cols();
  for (Eigen::Index i = 0; i + 1 < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const double v = (q(k, i + 1) - q(k, i)) / ts;
      const double e = v * v - vm2;
      if (e <= 0.0) continue;
      J += e * e;
      const double dv = scale * 2.0 * e * 2.0 * v / ts;  // dJ/dQ_{i+1}
      grad(k, i + 1) += dv;
      grad(k, i) -= dv;
    }
  for (Eigen::Index i = 0; i + 2 < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const double a = (q(k, i + 2) - 2.0 * q(k, i + 1) + q(k, i)) / (ts * ts);
      const double e = a * a - am2;
      if (e <= 0.0) continue;
      J += e * e;
      const double da = scale * 2.0 * e * 2.0 * a / (ts * ts);
      grad(k, i + 2) += da;
      grad(k, i + 1) -= 2.0 * da;
      grad(k, i) += da;
    }
  return J;
}

double EndpointCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  const Eigen::Index n = q.cols();
  if (n < 3) return 0.0;
  const Eigen::Vector3d e = (q.col(n - 3) + 4.0 * q.col(n - 2) + q.col(n - 1)) / 6.0 - goal_;
  const Eigen::Vector3d g = scale * 2.0 * e;
  grad.col(n - 3) += g / 6.0;
  grad.col(n - 2) += g * (4.0 / 6.0);
  grad.col(n - 1) += g / 6.0;
  return e.squaredNorm();
}

namespace baseline_detail {

RobotBody grown_body(const RobotBody& b, double margin) {
  RobotBody g = b;
  g.box_size.array() += 2.0 * margin;
  g.cylinder_radius += margin;
  g.cylinder_height += 2.0 * margin;
  return g;
}

RobotBody footprint_box(const RobotBody& b, double margin) {
  RobotBody g;
  g.shape = RobotBody::Shape::Box;
  // The footprint radius of the GROWN body: a box grown by `margin` on every side reaches
  // |(hx + margin, hy + margin)| at 45 deg, more than footprint_radius() + margin (by up to
  // margin (sqrt 2 - 1)), and the final check (body_collides with the grown body at the
  // trajectory's yaw) sees that reach. The same rule as detail::body_reach.
  const double r = b.shape == RobotBody::Shape::Box ? (0.5 * b.box_size.head<2>() + Eigen::Vector2d::Constant(margin)).norm()
                                                    : b.cylinder_radius + margin;
  // + 2 mm: body_collides shrinks the box by 1 mm.
  g.box_size = Eigen::Vector3d(2.0 * r + 2e-3, 2.0 * r + 2e-3, 2.0 * (b.half_height() + margin) + 2e-3);
  return g;
}

CspaceMap::CspaceMap(const map::OccupancyQuery& base, const RobotBody& body, double margin, int map_inflation_cells)
    : base_(&base), box_(footprint_box(body, margin)), near_(grown_body(body, margin)), k_(map_inflation_cells) {}

void CspaceMap::set_relax(const Eigen::Vector3d& centre, double radius, double yaw) {
  relax_c_ = centre;
  relax_r_ = radius;
  relax_yaw_ = yaw;
}

bool CspaceMap::is_occupied_inflated(const Eigen::Vector3d& p, map::Predictions pr) const {
  if (!p.allFinite()) return true;
  if (relax_r_ > 0.0 && (p - relax_c_).norm() <= relax_r_) return body_collides(*base_, near_, p, relax_yaw_, k_, pr);
  return body_collides(*base_, box_, p, 0.0, k_, pr);
}

bool CspaceMap::ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated, map::Predictions pr,
                            Eigen::Vector3d* hit) const {
  return map::ray_blocked_by_samples(*this, from, to, inflated, pr, 0.5 * resolution(), hit);
}

std::vector<Mode> classify_modes(const Eigen::MatrixXd& q, const GroundJudge& judge) {
  std::vector<Mode> m(static_cast<std::size_t>(q.cols()));
  Mode prev = q.cols() > 0 ? judge.classify(q(2, 0)) : Mode::Ground;
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    prev = judge.classify(q(2, i), prev);
    m[static_cast<std::size_t>(i)] = prev;
  }
  return m;
}

bool trajectory_usable(const Trajectory& tr, const map::OccupancyQuery& m, const RobotBody& body, const RobotLimits& limits,
                       double tolerance, double dt, int map_inflation_cells, double fraction, std::string* why,
                       bool* over_limits) {
  const FeasibilityReport f = tr.check_feasibility(limits, tolerance);
  if (over_limits) *over_limits = !f.feasible;
  if (!f.feasible) {
    std::ostringstream s;
    s << "exceeds the limits (max |v| " << f.max_vel << ", max |a| " << f.max_acc << ")";
    *why = s.str();
    return false;
  }
  if (fraction >= 1.0) {
    const CollisionReport c = tr.check_collision(m, body, dt, -1e300, map_inflation_cells);
    if (!c.collision_free) {
      std::ostringstream s;
      s << "collides at t = " << (c.first_collision_t - tr.start_time()) << " s, p = " << c.first_collision_p.transpose();
      *why = s.str();
      return false;
    }
    return true;
  }
  const double t_end = tr.start_time() + fraction * tr.duration();
  for (double t = tr.start_time(); t <= t_end; t += dt) {
    const Setpoint sp = tr.sample(t);
    if (body_collides(m, body, sp.p, sp.yaw, map_inflation_cells)) {
      std::ostringstream s;
      s << "collides at t = " << (t - tr.start_time()) << " s, p = " << sp.p.transpose();
      *why = s.str();
      return false;
    }
  }
  return true;
}

namespace {

// One polyline segment of the speed profile: from speed va to vb over length L with
// accelerations +-a, peak at most vc (accelerate, cruise, decelerate).
struct SegProfile {
  double va = 0, vp = 0, vb = 0, a = 1, L = 0;
  double t1 = 0, t2 = 0, t3 = 0, d1 = 0, d2 = 0;
  double duration() const { return t1 + t2 + t3; }
  double s_at(double t) const {
    if (t <= t1) return va * t + 0.5 * a * t * t;
    if (t <= t1 + t2) return d1 + vp * (t - t1);
    const double u = std::min(t - t1 - t2, t3);
    return std::min(L, d1 + d2 + vp * u - 0.5 * a * u * u);
  }
};

SegProfile make_profile(double va, double vb, double vc, double a, double L) {
  SegProfile p;
  p.va = va;
  p.vb = vb;
  p.a = a;
  p.L = L;
  // The passes make |vb^2 - va^2| <= 2 a L; the peak where accelerating and decelerating meet.
  double vp = std::sqrt(std::max(0.0, a * L + 0.5 * (va * va + vb * vb)));
  vp = std::max(std::max(va, vb), std::min(vp, vc));
  p.vp = vp;
  p.t1 = (vp - va) / a;
  p.d1 = (vp * vp - va * va) / (2.0 * a);
  p.t3 = (vp - vb) / a;
  const double d3 = (vp * vp - vb * vb) / (2.0 * a);
  p.d2 = std::max(0.0, L - p.d1 - d3);
  p.t2 = vp > 1e-9 ? p.d2 / vp : 0.0;
  if (p.duration() <= 0.0 && L > 0.0) p.t2 = L / std::max(vp, 1e-3);  // degenerate: crawl
  return p;
}

}  // namespace

PolylineFit fit_polyline(const std::vector<Eigen::Vector3d>& poly_in, const Eigen::Vector3d& v0, const Eigen::Vector3d& a0,
                         double v_cruise, double accel, double ts_max, int min_samples,
                         const PolylineProfileOptions& options) {
  // Drop repeated points.
  std::vector<Eigen::Vector3d> poly;
  for (const Eigen::Vector3d& p : poly_in)
    if (poly.empty() || (p - poly.back()).norm() > 1e-9) poly.push_back(p);
  if (poly.size() < 2) poly.push_back(poly.front() + Eigen::Vector3d(1e-6, 0, 0));
  const std::size_t m = poly.size();
  std::vector<double> len(m - 1);
  for (std::size_t i = 0; i + 1 < m; ++i) len[i] = (poly[i + 1] - poly[i]).norm();
  // Vertex speeds: the start speed along the first segment, rest at the end, corners slowed by
  // their turn angle (0 deg: cruise, >= 90 deg: 20 % of it), then forward / backward passes
  // so that every segment can be run within +-accel.
  std::vector<double> vv(m, v_cruise);
  const Eigen::Vector3d dir0 = (poly[1] - poly[0]).normalized();
  vv[0] = std::clamp(v0.dot(dir0), 0.0, std::max(v_cruise, v0.norm()));
  vv[m - 1] = 0.0;
  for (std::size_t i = 1; i + 1 < m; ++i) {
    const Eigen::Vector3d u = (poly[i] - poly[i - 1]).normalized(), w = (poly[i + 1] - poly[i]).normalized();
    const double th = std::acos(std::clamp(u.dot(w), -1.0, 1.0));
    if (options.corner_dv > 0.0) {
      const double turn = 2.0 * std::sin(0.5 * th);  // |w - u|: speed change per unit speed
      vv[i] = turn > 1e-12 ? std::min(v_cruise, options.corner_dv / turn) : v_cruise;
      continue;
    }
    const double f = std::clamp(1.0 - 0.8 * th / (0.5 * 3.14159265358979323846), 0.2, 1.0);
    vv[i] = v_cruise * f;
  }
  for (std::size_t i = 1; i < m; ++i) vv[i] = std::min(vv[i], std::sqrt(vv[i - 1] * vv[i - 1] + 2.0 * accel * len[i - 1]));
  for (std::size_t i = m - 1; i-- > 0;) {
    const double lim = std::sqrt(vv[i + 1] * vv[i + 1] + 2.0 * accel * len[i]);
    if (i == 0 && vv[0] > lim) continue;  // the start speed is given: its segment brakes harder
    vv[i] = std::min(vv[i], lim);
  }
  std::vector<SegProfile> segs(m - 1);
  std::vector<double> t0(m, 0.0);
  for (std::size_t i = 0; i + 1 < m; ++i) {
    double a = accel;
    const double need = std::abs(vv[i + 1] * vv[i + 1] - vv[i] * vv[i]) / (2.0 * len[i]);
    if (need > a) a = need;  // only the first segment after a fast start
    segs[i] = make_profile(vv[i], vv[i + 1], std::max(v_cruise, vv[i]), a, len[i]);
    t0[i + 1] = t0[i] + segs[i].duration();
  }
  const double T_path = t0[m - 1];
  // The start velocity's part that the first segment's profile does not carry.
  Eigen::Vector3d rest = Eigen::Vector3d::Zero();
  double T_rest = 0.0;
  if (options.absorb_start_velocity) {
    rest = v0 - vv[0] * dir0;
    if (rest.norm() > 1e-6 && accel > 0.0) T_rest = 4.0 * rest.norm() / accel;
    else rest.setZero();
  }
  const double T = std::max(T_path, T_rest);
  auto at_time = [&](double t) -> Eigen::Vector3d {
    Eigen::Vector3d off = Eigen::Vector3d::Zero();
    if (t > 0.0 && t < T_rest) {
      const double u = 1.0 - t / T_rest;
      off = rest * (t * u * u);
    }
    if (t <= 0.0) return poly.front();
    if (t >= T_path) return poly.back() + off;
    std::size_t i = static_cast<std::size_t>(std::upper_bound(t0.begin(), t0.end(), t) - t0.begin()) - 1;
    i = std::min(i, m - 2);
    const double s = segs[i].s_at(t - t0[i]);
    return poly[i] + (poly[i + 1] - poly[i]) * (len[i] > 0.0 ? s / len[i] : 0.0) + off;
  };
  PolylineFit f;
  f.duration = T;
  const int n = std::max(std::max(1, min_samples - 1), static_cast<int>(std::ceil(T / ts_max - 1e-9)));
  f.ts = T / n;
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(static_cast<std::size_t>(n) + 1);
  for (int k = 0; k <= n; ++k) pts.push_back(k == n ? poly.back() : at_time(k * f.ts));
  f.bd.start_vel = v0;
  f.bd.start_acc = a0;
  f.q = UniformBspline::parameterize_to_bspline(f.ts, pts, f.bd);
  // Pin the start and end positions exactly (the least-squares fit trades them against the
  // boundary derivatives): shifting the three boundary control points together keeps the
  // boundary velocity and acceleration.
  const Eigen::Index N = f.q.cols();
  const Eigen::Vector3d es = poly.front() - (f.q.col(0) + 4.0 * f.q.col(1) + f.q.col(2)) / 6.0;
  for (int c = 0; c < 3; ++c) f.q.col(c) += es;
  const Eigen::Vector3d ee = poly.back() - (f.q.col(N - 3) + 4.0 * f.q.col(N - 2) + f.q.col(N - 1)) / 6.0;
  for (Eigen::Index c = N - 3; c < N; ++c) f.q.col(c) += ee;
  return f;
}

UniformBspline reallocate_until_feasible(UniformBspline sp, const BoundaryDerivatives& bd, const RobotLimits& limits,
                                         double tolerance, int rounds, const std::vector<Mode>& modes, double ground_z) {
  for (int r = 0; r < rounds; ++r) {
    const FeasibilityReport fr = sp.check_feasibility(limits.max_vel, limits.max_acc, tolerance);
    if (fr.feasible) break;
    UniformBspline re = sp.reallocate_time(fr.ratio * 1.02, bd);
    if (re.num_control_points() != sp.num_control_points() || re.num_control_points() < 6) break;
    Eigen::MatrixXd q = re.control_points();
    // Keep the start and end positions (the least-squares re-fit trades them against the
    // boundary derivatives): shift the three boundary control points together.
    const Eigen::MatrixXd& q0 = sp.control_points();
    const Eigen::Index N = q.cols();
    const Eigen::Vector3d es = (q0.col(0) + 4.0 * q0.col(1) + q0.col(2) - q.col(0) - 4.0 * q.col(1) - q.col(2)) / 6.0;
    const Eigen::Vector3d ee = (q0.col(N - 3) + 4.0 * q0.col(N - 2) + q0.col(N - 1) - q.col(N - 3) - 4.0 * q.col(N - 2) -
                                q.col(N - 1)) / 6.0;
    for (int c = 0; c < 3; ++c) {
      q.col(c) += es;
      q.col(N - 1 - c) += ee;
    }
    hold_floor(q, modes, ground_z);
    sp = UniformBspline(q, re.knot_interval());
  }
  return sp;
}

}  // namespace baseline_detail
}  // namespace henav::plan
