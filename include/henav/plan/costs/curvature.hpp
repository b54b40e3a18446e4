#pragma once
// Curvature / non-holonomic cost on ground control points (HE-Nav paper §IV J_n; TABV §4.3 of
// planner-spec.md). For each run of three consecutive ground points Q_i, Q_{i+1}, Q_{i+2}, in xy:
//   a = Q_{i+1} - Q_i, b = Q_{i+2} - Q_{i+1}, phi = |atan2(a x b, a . b)| (turn angle),
//   kappa = phi / |a|,  J_n += (kappa - kappa_max)^2 where kappa > kappa_max (0.5 rad/m, TABV).
// The gradient is the true derivative (atan2 form, no sqrt(1 - cos^2) singularity), unlike
// TABV's, which projects positions instead of differences. Near rest the term fades out (ours):
// each run is weighted by w(|a|) w(|b|), a C1 smoothstep from 0 at l0 to 1 at 2 l0, l0 =
// kRestSpeedFraction * max_vel * dt (a segment that short is the robot at under 5 % of its speed).
// Without it the rest-to-rest ends, whose last points a least-squares fit leaves ~1e-4 m apart,
// gave kappa in the hundreds and gradients the line search could not follow (NLopt FAILURE,
// measured in docs/plan-backend.md). Default weight 0.1 is ours: TABV uses 1e-4 and AGRNav
// 5e-3 against a ts-scaled smoothness of weight 10, which does not transfer to EGO's unscaled
// J_s. No allocation.
#include "henav/plan/cost_term.hpp"

namespace henav::plan {

class HENAV_API CurvatureCost final : public CostTerm {
 public:
  static constexpr double kRestSpeedFraction = 0.05;
  explicit CurvatureCost(double weight = 0.1, double kappa_max = 0.5) : CostTerm(weight), kappa_max_(kappa_max) {}
  std::string_view name() const noexcept override { return "curvature"; }
  double kappa_max() const noexcept { return kappa_max_; }
  void set_kappa_max(double k) noexcept { kappa_max_ = k; }

 protected:
  double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) override;

 private:
  double kappa_max_ = 0.5;
};

}  // namespace henav::plan
