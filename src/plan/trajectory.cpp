#include "henav/plan/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "henav/core/error.hpp"

namespace henav::plan {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap(double a) { return std::remainder(a, 2.0 * kPi); }

}  // namespace

Trajectory::Trajectory(UniformBspline spline, std::vector<Mode> modes, double start_time, const GroundJudge& judge,
                       std::optional<double> initial_yaw, const TrajectoryYawOptions& yaw)
    : spline_(std::move(spline)), modes_(std::move(modes)), t0_(start_time) {
  if (spline_.degree() != 3 || spline_.num_control_points() < 4)
    throw Error(ErrorCode::InvalidArgument, "Trajectory: the spline must be a cubic with >= 4 control points");
  if (!std::isfinite(start_time)) throw Error(ErrorCode::InvalidArgument, "Trajectory: start_time is not finite");
  const int n = spline_.num_control_points();
  if (modes_.empty()) {
    modes_.resize(static_cast<std::size_t>(n));
    Mode prev = judge.classify(spline_.control_points()(2, 0));
    for (int i = 0; i < n; ++i) {
      prev = i == 0 ? prev : judge.classify(spline_.control_points()(2, i), prev);
      modes_[static_cast<std::size_t>(i)] = prev;
    }
  } else if (static_cast<int>(modes_.size()) != n) {
    throw Error(ErrorCode::InvalidArgument, "Trajectory: modes must have one entry per control point");
  }
  // Internally the spline starts at 0; t0_ shifts it.
  spline_ = UniformBspline(spline_.control_points(), spline_.knot_interval(), 3, 0.0);
  vel_ = spline_.derivative();
  acc_ = vel_.derivative();
  span_modes_.resize(static_cast<std::size_t>(n - 3));
  for (int s = 0; s < n - 3; ++s) {
    Mode m = Mode::Ground;
    for (int k = 0; k < 4; ++k)
      if (modes_[static_cast<std::size_t>(s + k)] == Mode::Aerial) m = Mode::Aerial;
    span_modes_[static_cast<std::size_t>(s)] = m;
  }
  build_yaw_table(initial_yaw, yaw);
}

Trajectory Trajectory::stop_at(const Eigen::Vector3d& p, Mode mode, double start_time, double yaw) {
  Eigen::MatrixXd q(3, 6);
  for (int i = 0; i < 6; ++i) q.col(i) = p;
  return Trajectory(UniformBspline(q, 1.0), std::vector<Mode>(6, mode), start_time, GroundJudge{}, yaw);
}

int Trajectory::span_of(double tl) const {
  const int spans = static_cast<int>(span_modes_.size());
  if (spans == 0) return 0;
  const int s = static_cast<int>(std::floor(tl / spline_.knot_interval()));
  return std::clamp(s, 0, spans - 1);
}

void Trajectory::build_yaw_table(std::optional<double> initial_yaw, const TrajectoryYawOptions& o) {
  const double T = spline_.duration();
  const int steps = static_cast<int>(std::ceil(T / kYawDt)) + 1;
  yaw_table_.assign(static_cast<std::size_t>(steps), 0.0);
  // Before the first motion: the given yaw, else the heading of the first horizontal motion.
  double yaw = 0.0;
  if (initial_yaw && std::isfinite(*initial_yaw)) {
    yaw = wrap(*initial_yaw);
  } else {
    for (int k = 0; k < steps; ++k) {
      const Eigen::Vector3d v = vel_.evaluate(std::min(T, k * kYawDt));
      if (v.head<2>().norm() > o.stopped_speed) {
        yaw = std::atan2(v.y(), v.x());
        break;
      }
    }
  }
  for (int k = 0; k < steps; ++k) {
    const double t = std::min(T, k * kYawDt);
    const Eigen::Vector3d v = vel_.evaluate(t);
    if (span_modes_[static_cast<std::size_t>(span_of(t))] == Mode::Ground) {
      if (v.head<2>().norm() > o.stopped_speed) yaw = std::atan2(v.y(), v.x());
    } else {
      const Eigen::Vector3d d = spline_.evaluate(std::min(T, t + o.look_ahead_s)) - spline_.evaluate(t);
      if (d.head<2>().norm() >= o.min_look_ahead_m) {
        const double target = std::atan2(d.y(), d.x());
        const double max_step = o.max_aerial_yaw_rate * kYawDt;
        yaw = wrap(yaw + std::clamp(wrap(target - yaw), -max_step, max_step));
      }
    }
    yaw_table_[static_cast<std::size_t>(k)] = yaw;
  }
}

Mode Trajectory::mode_at(double t) const {
  if (empty()) return modes_.empty() ? Mode::Ground : modes_.front();
  if (t - t0_ >= spline_.duration()) return modes_.back();
  const double tl = std::clamp(t - t0_, 0.0, spline_.duration());
  return span_modes_[static_cast<std::size_t>(span_of(tl))];
}

Setpoint Trajectory::sample(double t) const {
  Setpoint s;
  s.t = t;
  if (empty()) return s;
  const double T = spline_.duration();
  const double tl = std::clamp(t - t0_, 0.0, T);
  s.p = spline_.evaluate(tl);
  if (t - t0_ <= T) {
    s.v = vel_.evaluate(tl);
    s.a = acc_.evaluate(tl);
  }
  s.mode = t - t0_ >= T ? modes_.back() : span_modes_[static_cast<std::size_t>(span_of(tl))];
  const double f = tl / kYawDt;
  const std::size_t i = std::min(static_cast<std::size_t>(f), yaw_table_.size() - 1);
  const std::size_t j = std::min(i + 1, yaw_table_.size() - 1);
  const double w = std::clamp(f - static_cast<double>(i), 0.0, 1.0);
  s.yaw = wrap(yaw_table_[i] + w * wrap(yaw_table_[j] - yaw_table_[i]));
  return s;
}

int Trajectory::mode_switches() const {
  int n = 0;
  for (std::size_t i = 1; i < span_modes_.size(); ++i)
    if (span_modes_[i] != span_modes_[i - 1]) ++n;
  if (!span_modes_.empty() && modes_.back() != span_modes_.back()) ++n;  // touch-down at the end
  return n;
}

EnergyBreakdown Trajectory::energy_breakdown(const EnergyModel& model, double dt) const {
  if (empty()) return {};
  if (!(dt > 0.0)) dt = 0.01;
  const double T = spline_.duration();
  const int steps = static_cast<int>(std::ceil(T / dt - 1e-9));
  std::vector<TimedMode> samples;
  samples.reserve(static_cast<std::size_t>(steps) + 1);
  for (int k = 0; k <= steps; ++k) {
    const double t = std::min(T, k * dt);
    samples.push_back({t, k == steps ? modes_.back() : span_modes_[static_cast<std::size_t>(span_of(t))]});
  }
  return plan::energy_breakdown(model, samples);
}

FeasibilityReport Trajectory::check_feasibility(const RobotLimits& limits, double tolerance,
                                                VelocityCheck velocity) const {
  if (empty()) return {};
  return spline_.check_feasibility(limits.max_vel, limits.max_acc, tolerance, velocity);
}

namespace {
// Cell coordinates whose inflated queries (+- k cells) cover cells lo..hi.
int cover(int lo, int hi, int k, int* out) {
  if (k <= 0) {
    int n = 0;
    for (int c = lo; c <= hi && n < 64; ++c) out[n++] = c;
    return n;
  }
  if (hi - lo + 1 <= 2 * k + 1) {
    out[0] = lo + (hi - lo) / 2;
    return 1;
  }
  int n = 0;
  for (int c = lo + k; c - k <= hi && n < 64; c += 2 * k + 1) out[n++] = std::min(c, hi - k);
  return n;
}
}  // namespace

bool body_collides(const map::OccupancyQuery& map, const RobotBody& body, const Eigen::Vector3d& p, double yaw,
                   int k, map::Predictions predictions) {
  const double res = map.resolution() > 0.0 ? map.resolution() : 0.1;
  double ext[3];
  if (body.shape == RobotBody::Shape::Box) {
    const double c = std::abs(std::cos(yaw)), s = std::abs(std::sin(yaw));
    ext[0] = c * 0.5 * body.box_size.x() + s * 0.5 * body.box_size.y();
    ext[1] = s * 0.5 * body.box_size.x() + c * 0.5 * body.box_size.y();
  } else {
    ext[0] = ext[1] = body.cylinder_radius;
  }
  ext[2] = body.half_height();
  int q[3][64];
  int n[3];
  for (int a = 0; a < 3; ++a) {
    const double e = std::max(0.0, ext[a] - 1e-3);
    const int lo = static_cast<int>(std::floor((p[a] - e) / res));
    const int hi = static_cast<int>(std::floor((p[a] + e) / res));
    n[a] = cover(lo, hi, k, q[a]);
  }
  for (int iz = 0; iz < n[2]; ++iz)
    for (int iy = 0; iy < n[1]; ++iy)
      for (int ix = 0; ix < n[0]; ++ix) {
        const Eigen::Vector3d c((q[0][ix] + 0.5) * res, (q[1][iy] + 0.5) * res, (q[2][iz] + 0.5) * res);
        if (k <= 0 ? map.state(c, predictions) == map::CellState::Occupied : map.is_occupied_inflated(c, predictions))
          return true;
      }
  return false;
}

CollisionReport Trajectory::check_collision(const map::OccupancyQuery& map, const RobotBody& body, double dt,
                                            double from, int map_inflation_cells,
                                            map::Predictions predictions) const {
  CollisionReport rep;
  if (empty()) return rep;
  if (!(dt > 0.0)) dt = 0.01;
  const double t_end = end_time();
  double t = std::max(from, t0_);
  for (;;) {
    const bool last = t >= t_end;
    const Setpoint sp = sample(std::min(t, t_end));
    if (body_collides(map, body, sp.p, sp.yaw, map_inflation_cells, predictions)) {
      rep.collision_free = false;
      rep.first_collision_t = sp.t;
      rep.first_collision_p = sp.p;
      return rep;
    }
    if (last) break;
    t = std::min(t + dt, t_end);
  }
  return rep;
}

}  // namespace henav::plan
