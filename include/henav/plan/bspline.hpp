#pragma once
// UniformBspline: a uniform B-spline of degree 0..3 with 3 x N control points and knot interval
// dt (EGO-Planner's UniformBspline, planner-spec.md §2.1, §2.7). A cubic is the trajectory; its
// derivative() splines give velocity (quadratic), acceleration (linear) and jerk (constant)
// with control points V_i = (Q_{i+1} - Q_i) / dt, A_i = (V_{i+1} - V_i) / dt, J_i likewise.
//
// Time: the spline is defined on [start_time, start_time + (N - degree) * dt]; evaluate() clamps
// t to that range. Evaluation (de Boor on fixed-size stack arrays) allocates nothing; a
// derivative() or parameterisation allocates its result.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "henav/export.hpp"

namespace henav::plan {

// Start/end velocity and acceleration that parameterize_to_bspline() pins (EGO's
// start_end_derivative list: v0, v1, a0, a1).
struct BoundaryDerivatives {
  Eigen::Vector3d start_vel = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_vel = Eigen::Vector3d::Zero();
  Eigen::Vector3d start_acc = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_acc = Eigen::Vector3d::Zero();
};

// What check_feasibility holds the velocity limit against. The acceleration of a cubic is
// piecewise linear between its control points, so there the polygon is exact.
enum class VelocityCheck : std::uint8_t {
  ControlPolygon,  // every velocity control point (EGO checkFeasibility; conservative)
  // The first two velocity control points, v0 -/+ a0 * dt / 2, are fixed by a start state (v0,
  // a0) and can exceed the limit where the curve does not: for them the curve's own velocity
  // on the first two segments (exact maxima); the other points as EGO (ours).
  CurveAtStart,
};

// Result of UniformBspline::check_feasibility (EGO checkFeasibility, §2.7).
struct FeasibilityReport {
  bool feasible = true;
  double max_vel = 0.0;  // largest |component| over the velocity control points (see VelocityCheck)
  double max_acc = 0.0;  // largest |component| over the acceleration control points
  // Time-stretch ratio that brings both back within limits: max(v/v_lim, sqrt(a/a_lim)), >= 1.
  double ratio = 1.0;
};

class HENAV_API UniformBspline {
 public:
  static constexpr int kMaxDegree = 3;

  UniformBspline() = default;
  // Throws henav::Error(InvalidArgument) when degree is outside 0..3, control_points has fewer
  // than degree + 1 columns or not 3 rows, or dt is not finite and > 0.
  UniformBspline(Eigen::MatrixXd control_points, double dt, int degree = 3, double start_time = 0.0);

  const Eigen::MatrixXd& control_points() const { return q_; }
  int num_control_points() const { return static_cast<int>(q_.cols()); }
  int degree() const { return degree_; }
  double knot_interval() const { return dt_; }
  double start_time() const { return t0_; }
  double end_time() const { return t0_ + duration(); }
  double duration() const { return (q_.cols() - degree_) * dt_; }

  // Position at t (clamped to [start_time, end_time]). No allocation.
  Eigen::Vector3d evaluate(double t) const;
  // The derivative spline (degree - 1, N - 1 control points, same dt and time range). Throws
  // Error(InvalidArgument) on a degree-0 spline.
  UniformBspline derivative() const;

  // EGO checkFeasibility: every velocity / acceleration control point, per axis, against
  // limit * (1 + tolerance) + 1e-4. Only for cubics (degree 3). VelocityCheck::CurveAtStart
  // judges the start's fixed velocity points on the curve instead: for a start (v0, a0) near
  // the limits no optimisation or re-allocation can lower v0 - a0 * dt / 2 (it grows with dt).
  FeasibilityReport check_feasibility(double max_vel, double max_acc, double tolerance,
                                      VelocityCheck velocity = VelocityCheck::ControlPolygon) const;

  // EGO lengthenTime(ratio) + re-fit (§2.7): knots 5 .. m-5 are stretched by `ratio` (the first
  // and last few keep their spacing so the boundary state is kept), the stretched spline is
  // sampled at N - 3 equal steps and re-fitted with parameterize_to_bspline and `boundary`.
  // Returns the re-fitted uniform cubic; `samples` (optional) receives the sample points, the
  // refinement's reference points (§2.8). ratio <= 1 returns a copy and the knot samples.
  UniformBspline reallocate_time(double ratio, const BoundaryDerivatives& boundary,
                                 std::vector<Eigen::Vector3d>* samples = nullptr) const;

  // EGO parameterizeToBspline (§2.1): least-squares control points (3 x (K + 2)) of a uniform
  // cubic with interval ts whose knot points match `points` (K >= 2) and whose start/end
  // velocity and acceleration match `boundary`. Position rows (1,4,1)/6, velocity rows
  // (-1,0,1)/(2 ts), acceleration rows (1,-2,1)/ts^2; column-pivoting QR per axis.
  // Throws Error(InvalidArgument) for K < 2, ts <= 0 or a non-finite input.
  static Eigen::MatrixXd parameterize_to_bspline(double ts, const std::vector<Eigen::Vector3d>& points,
                                                 const BoundaryDerivatives& boundary);

 private:
  Eigen::MatrixXd q_ = Eigen::MatrixXd::Zero(3, 4);
  double dt_ = 1.0;
  int degree_ = 3;
  double t0_ = 0.0;
};

// de Boor on an explicit (possibly non-uniform) knot vector of size N + degree + 1: the curve
// at t in [knots[degree], knots[N]] (clamped). For reallocate_time and as a test reference.
HENAV_API Eigen::Vector3d de_boor(const Eigen::MatrixXd& control_points, const std::vector<double>& knots,
                                  int degree, double t);

}  // namespace henav::plan
