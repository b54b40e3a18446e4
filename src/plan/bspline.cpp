#include "henav/plan/bspline.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/QR>

#include "henav/core/error.hpp"

namespace henav::plan {
namespace {

bool all_finite(const Eigen::Vector3d& v) { return v.allFinite(); }

// Uniform B-spline basis weights on one segment, u in [0, 1].
void uniform_basis(int degree, double u, double* b) {
  switch (degree) {
    case 3: {
      const double u2 = u * u, u3 = u2 * u, w = 1.0 - u;
      b[0] = w * w * w / 6.0;
      b[1] = (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0;
      b[2] = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0;
      b[3] = u3 / 6.0;
      return;
    }
    case 2: {
      const double w = 1.0 - u;
      b[0] = 0.5 * w * w;
      b[1] = 0.5 * (-2.0 * u * u + 2.0 * u + 1.0);
      b[2] = 0.5 * u * u;
      return;
    }
    case 1:
      b[0] = 1.0 - u;
      b[1] = u;
      return;
    default:
      b[0] = 1.0;
      return;
  }
}

}  // namespace

UniformBspline::UniformBspline(Eigen::MatrixXd control_points, double dt, int degree, double start_time)
    : q_(std::move(control_points)), dt_(dt), degree_(degree), t0_(start_time) {
  if (degree_ < 0 || degree_ > kMaxDegree)
    throw Error(ErrorCode::InvalidArgument, "degree must be in 0..3, got " + std::to_string(degree_),
                "UniformBspline");
  if (q_.rows() != 3 || q_.cols() < degree_ + 1)
    throw Error(ErrorCode::InvalidArgument,
                "control points must be 3 x N with N >= degree + 1, got " + std::to_string(q_.rows()) + " x " +
                    std::to_string(q_.cols()),
                "UniformBspline");
  if (!std::isfinite(dt_) || !(dt_ > 0.0))
    throw Error(ErrorCode::InvalidArgument, "knot interval must be finite and > 0", "UniformBspline");
  if (!std::isfinite(t0_)) throw Error(ErrorCode::InvalidArgument, "start time must be finite", "UniformBspline");
}

Eigen::Vector3d UniformBspline::evaluate(double t) const {
  const int segments = static_cast<int>(q_.cols()) - degree_;
  double s = (t - t0_) / dt_;
  if (!(s > 0.0)) s = 0.0;  // also catches NaN
  if (s > segments) s = segments;
  int seg = static_cast<int>(s);
  if (seg >= segments) seg = segments - 1;
  if (segments == 0) seg = 0;
  const double u = s - seg;
  double b[kMaxDegree + 1];
  uniform_basis(degree_, u, b);
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int j = 0; j <= degree_; ++j) p += b[j] * q_.col(seg + j);
  return p;
}

UniformBspline UniformBspline::derivative() const {
  if (degree_ == 0)
    throw Error(ErrorCode::InvalidArgument, "a degree-0 spline has no derivative spline", "UniformBspline");
  const Eigen::Index n = q_.cols();
  Eigen::MatrixXd d = (q_.rightCols(n - 1) - q_.leftCols(n - 1)) / dt_;
  return UniformBspline(std::move(d), dt_, degree_ - 1, t0_);
}

namespace {

// Largest |component| of a cubic's velocity on segment i: the quadratic B-spline of V_i, V_i+1,
// V_i+2 (the control-polygon velocities) peaks at an end or where its derivative, linear from
// d0 = V_i+1 - V_i to d1 = V_i+2 - V_i+1, changes sign.
double segment_max_velocity(const Eigen::MatrixXd& q, Eigen::Index i, double inv_dt) {
  const Eigen::Vector3d v0 = (q.col(i + 1) - q.col(i)) * inv_dt;
  const Eigen::Vector3d v1 = (q.col(i + 2) - q.col(i + 1)) * inv_dt;
  const Eigen::Vector3d v2 = (q.col(i + 3) - q.col(i + 2)) * inv_dt;
  double m = 0.0;
  for (int a = 0; a < 3; ++a) {
    m = std::max({m, std::abs(0.5 * (v0[a] + v1[a])), std::abs(0.5 * (v1[a] + v2[a]))});
    const double d0 = v1[a] - v0[a], d1 = v2[a] - v1[a];
    if (d0 * d1 < 0.0) {
      const double s = d0 / (d0 - d1);
      m = std::max(m, std::abs(0.5 * ((1.0 - s) * (1.0 - s) * v0[a] + (-2.0 * s * s + 2.0 * s + 1.0) * v1[a] +
                                      s * s * v2[a])));
    }
  }
  return m;
}

}  // namespace

FeasibilityReport UniformBspline::check_feasibility(double max_vel, double max_acc, double tolerance,
                                                    VelocityCheck velocity) const {
  FeasibilityReport r;
  if (degree_ != 3)
    throw Error(ErrorCode::InvalidArgument, "check_feasibility needs a cubic", "UniformBspline");
  const double v_lim = max_vel * (1.0 + tolerance) + 1e-4;
  const double a_lim = max_acc * (1.0 + tolerance) + 1e-4;
  const Eigen::Index n = q_.cols();
  const double inv_dt = 1.0 / dt_, inv_dt2 = inv_dt * inv_dt;
  // Velocity control points the start fixes (CurveAtStart): judged on the curve instead.
  const Eigen::Index fixed = velocity == VelocityCheck::CurveAtStart ? std::min<Eigen::Index>(2, n - 3) : 0;
  for (Eigen::Index i = 0; i < fixed; ++i)
    r.max_vel = std::max(r.max_vel, segment_max_velocity(q_, i, inv_dt));
  for (Eigen::Index i = fixed; i + 1 < n; ++i) {
    const double v = ((q_.col(i + 1) - q_.col(i)) * inv_dt).cwiseAbs().maxCoeff();
    r.max_vel = std::max(r.max_vel, v);
  }
  for (Eigen::Index i = 0; i + 2 < n; ++i) {
    const double a = ((q_.col(i + 2) - 2.0 * q_.col(i + 1) + q_.col(i)) * inv_dt2).cwiseAbs().maxCoeff();
    r.max_acc = std::max(r.max_acc, a);
  }
  r.feasible = r.max_vel <= v_lim && r.max_acc <= a_lim;
  // EGO checkRatio: against the limits without tolerance.
  r.ratio = std::max({1.0, r.max_vel / max_vel, std::sqrt(r.max_acc / max_acc)});
  return r;
}

UniformBspline UniformBspline::reallocate_time(double ratio, const BoundaryDerivatives& boundary,
                                               std::vector<Eigen::Vector3d>* samples) const {
  if (degree_ != 3) throw Error(ErrorCode::InvalidArgument, "reallocate_time needs a cubic", "UniformBspline");
  if (!std::isfinite(ratio)) throw Error(ErrorCode::InvalidArgument, "ratio must be finite", "UniformBspline");
  const int n = static_cast<int>(q_.cols());
  const int m = n + degree_;  // last knot index
  std::vector<double> knots(static_cast<std::size_t>(m + 1));
  for (int k = 0; k <= m; ++k) knots[static_cast<std::size_t>(k)] = t0_ + (k - degree_) * dt_;
  if (ratio > 1.0) {
    // EGO lengthenTime: stretch knots num1..num2 linearly, shift the rest.
    int num1 = 5;
    int num2 = m - 5;
    if (num2 <= num1) {  // too short for EGO's rule: stretch every interior knot
      num1 = 0;
      num2 = m;
    }
    const double delta = (ratio - 1.0) * (knots[static_cast<std::size_t>(num2)] - knots[static_cast<std::size_t>(num1)]);
    const double inc = delta / (num2 - num1);
    for (int i = num1 + 1; i <= num2; ++i) knots[static_cast<std::size_t>(i)] += (i - num1) * inc;
    for (int i = num2 + 1; i <= m; ++i) knots[static_cast<std::size_t>(i)] += delta;
  }
  const double t_begin = knots[static_cast<std::size_t>(degree_)];
  const double t_end = knots[static_cast<std::size_t>(n)];
  const int seg_num = n - 3;
  const double ts = (t_end - t_begin) / seg_num;
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(static_cast<std::size_t>(seg_num + 1));
  for (int k = 0; k <= seg_num; ++k) pts.push_back(de_boor(q_, knots, degree_, t_begin + k * ts));
  UniformBspline out(parameterize_to_bspline(ts, pts, boundary), ts, 3, t0_);
  if (samples) *samples = std::move(pts);
  return out;
}

Eigen::MatrixXd UniformBspline::parameterize_to_bspline(double ts, const std::vector<Eigen::Vector3d>& points,
                                                        const BoundaryDerivatives& boundary) {
  const int k = static_cast<int>(points.size());
  if (k < 2)
    throw Error(ErrorCode::InvalidArgument, "need at least 2 points, got " + std::to_string(k),
                "parameterize_to_bspline");
  if (!std::isfinite(ts) || !(ts > 0.0))
    throw Error(ErrorCode::InvalidArgument, "ts must be finite and > 0", "parameterize_to_bspline");
  for (const auto& p : points)
    if (!all_finite(p)) throw Error(ErrorCode::InvalidInput, "non-finite point", "parameterize_to_bspline");
  if (!all_finite(boundary.start_vel) || !all_finite(boundary.end_vel) || !all_finite(boundary.start_acc) ||
      !all_finite(boundary.end_acc))
    throw Error(ErrorCode::InvalidInput, "non-finite boundary derivative", "parameterize_to_bspline");

  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(k + 4, k + 2);
  Eigen::MatrixXd b(k + 4, 3);
  for (int i = 0; i < k; ++i) {
    a(i, i) = 1.0 / 6.0;
    a(i, i + 1) = 4.0 / 6.0;
    a(i, i + 2) = 1.0 / 6.0;
    b.row(i) = points[static_cast<std::size_t>(i)].transpose();
  }
  const double v = 0.5 / ts, acc = 1.0 / (ts * ts);
  a(k, 0) = -v;
  a(k, 2) = v;
  a(k + 1, k - 1) = -v;
  a(k + 1, k + 1) = v;
  a(k + 2, 0) = acc;
  a(k + 2, 1) = -2.0 * acc;
  a(k + 2, 2) = acc;
  a(k + 3, k - 1) = acc;
  a(k + 3, k) = -2.0 * acc;
  a(k + 3, k + 1) = acc;
  b.row(k) = boundary.start_vel.transpose();
  b.row(k + 1) = boundary.end_vel.transpose();
  b.row(k + 2) = boundary.start_acc.transpose();
  b.row(k + 3) = boundary.end_acc.transpose();
  const Eigen::MatrixXd x = a.colPivHouseholderQr().solve(b);  // (k + 2) x 3
  return x.transpose();
}

Eigen::Vector3d de_boor(const Eigen::MatrixXd& control_points, const std::vector<double>& knots, int degree,
                        double t) {
  const int n = static_cast<int>(control_points.cols());
  if (degree < 0 || degree > UniformBspline::kMaxDegree || n < degree + 1 ||
      static_cast<int>(knots.size()) != n + degree + 1)
    throw Error(ErrorCode::InvalidArgument, "knot vector must have N + degree + 1 entries", "de_boor");
  const double lo = knots[static_cast<std::size_t>(degree)];
  const double hi = knots[static_cast<std::size_t>(n)];
  if (!(t > lo)) t = lo;
  if (t > hi) t = hi;
  // Span k with knots[k] <= t < knots[k + 1], k in [degree, n - 1].
  int k = degree;
  while (k < n - 1 && t >= knots[static_cast<std::size_t>(k + 1)]) ++k;
  Eigen::Vector3d d[UniformBspline::kMaxDegree + 1];
  for (int j = 0; j <= degree; ++j) d[j] = control_points.col(j + k - degree);
  for (int r = 1; r <= degree; ++r) {
    for (int j = degree; j >= r; --j) {
      const double left = knots[static_cast<std::size_t>(j + k - degree)];
      const double right = knots[static_cast<std::size_t>(j + 1 + k - r)];
      const double denom = right - left;
      const double alpha = denom > 0.0 ? (t - left) / denom : 0.0;
      d[j] = (1.0 - alpha) * d[j - 1] + alpha * d[j];
    }
  }
  return d[degree];
}

}  // namespace henav::plan
